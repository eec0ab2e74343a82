#include "common/dds/map_query_messages.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

namespace rgbd::dds {

rgbd_msg::Vec3 to_msg(const Eigen::Vector3d& v) {
  rgbd_msg::Vec3 m;
  m.x(v.x());
  m.y(v.y());
  m.z(v.z());
  return m;
}

Eigen::Vector3d from_msg(const rgbd_msg::Vec3& m) {
  return {m.x(), m.y(), m.z()};
}

rgbd_msg::Occupancy to_msg(Occupancy occupancy) {
  switch (occupancy) {
    case Occupancy::kFree:
      return rgbd_msg::OCCUPANCY_FREE;
    case Occupancy::kOccupied:
      return rgbd_msg::OCCUPANCY_OCCUPIED;
    case Occupancy::kUnknown:
      break;
  }
  return rgbd_msg::OCCUPANCY_UNKNOWN;
}

Result<Occupancy> occupancy_from_msg(rgbd_msg::Occupancy occupancy) {
  switch (occupancy) {
    case rgbd_msg::OCCUPANCY_UNKNOWN:
      return Occupancy::kUnknown;
    case rgbd_msg::OCCUPANCY_FREE:
      return Occupancy::kFree;
    case rgbd_msg::OCCUPANCY_OCCUPIED:
      return Occupancy::kOccupied;
  }
  return Result<Occupancy>::failure("unknown occupancy value " +
                                    std::to_string(static_cast<int>(occupancy)));
}

rgbd_msg::MapFileFormat to_msg(MapFormat format) {
  return format == MapFormat::kFull ? rgbd_msg::MAP_FORMAT_FULL : rgbd_msg::MAP_FORMAT_BINARY;
}

Result<MapFormat> map_format_from_msg(rgbd_msg::MapFileFormat format) {
  switch (format) {
    case rgbd_msg::MAP_FORMAT_BINARY:
      return MapFormat::kBinary;
    case rgbd_msg::MAP_FORMAT_FULL:
      return MapFormat::kFull;
  }
  return Result<MapFormat>::failure("unknown map format " +
                                    std::to_string(static_cast<int>(format)));
}

// --- requests ------------------------------------------------------------------

namespace {

rgbd_msg::MapRequest request_of(rgbd_msg::MapQueryType type) {
  rgbd_msg::MapRequest m;
  m.type(type);
  return m;
}

}  // namespace

rgbd_msg::MapRequest to_msg(const PointsQuery& query) {
  rgbd_msg::MapRequest m = request_of(rgbd_msg::MAP_QUERY_POINTS);
  m.points().reserve(query.points.size());
  for (const Eigen::Vector3d& p : query.points) m.points().push_back(to_msg(p));
  return m;
}

rgbd_msg::MapRequest to_msg(const RayQuery& query) {
  rgbd_msg::MapRequest m = request_of(rgbd_msg::MAP_QUERY_RAY);
  m.origin(to_msg(query.origin));
  m.direction(to_msg(query.direction));
  m.max_range(query.max_range_m);
  m.ignore_unknown(query.ignore_unknown);
  return m;
}

rgbd_msg::MapRequest to_msg(const BoxQuery& query) {
  rgbd_msg::MapRequest m = request_of(rgbd_msg::MAP_QUERY_BOX);
  m.box_min(to_msg(query.min));
  m.box_max(to_msg(query.max));
  m.include_voxels(query.want_occupied_centres);
  constexpr size_t kMax32 = std::numeric_limits<uint32_t>::max();
  m.max_voxels(static_cast<uint32_t>(query.max_centres > kMax32 ? kMax32 : query.max_centres));
  return m;
}

// The column grid's region (elevation, step height): the box and the cell size.
rgbd_msg::MapRequest column_request(rgbd_msg::MapQueryType type, const ElevationQuery& query) {
  rgbd_msg::MapRequest m = request_of(type);
  m.box_min(to_msg(Eigen::Vector3d(query.min_xy.x(), query.min_xy.y(), query.z_min)));
  m.box_max(to_msg(Eigen::Vector3d(query.max_xy.x(), query.max_xy.y(), query.z_max)));
  m.cell_size(query.cell_size_m);
  return m;
}

rgbd_msg::MapRequest to_msg(const ElevationQuery& query) {
  return column_request(rgbd_msg::MAP_QUERY_ELEVATION, query);
}

rgbd_msg::MapRequest to_msg(const StepHeightQuery& query) {
  return column_request(rgbd_msg::MAP_QUERY_STEP_HEIGHT, query);
}

rgbd_msg::MapRequest map_bytes_request(MapFormat format) {
  rgbd_msg::MapRequest m = request_of(rgbd_msg::MAP_QUERY_FULL_MAP);
  m.format(to_msg(format));
  return m;
}

rgbd_msg::MapRequest summary_request() {
  return request_of(rgbd_msg::MAP_QUERY_STATS);
}

rgbd_msg::MapRequest save_request(const std::string& path) {
  rgbd_msg::MapRequest m = request_of(rgbd_msg::MAP_QUERY_SAVE);
  m.path(path);
  return m;
}

void from_msg(const rgbd_msg::MapRequest& msg, PointsQuery* query) {
  query->points.clear();
  query->points.reserve(msg.points().size());
  for (const rgbd_msg::Vec3& p : msg.points()) query->points.push_back(from_msg(p));
}

void from_msg(const rgbd_msg::MapRequest& msg, RayQuery* query) {
  query->origin = from_msg(msg.origin());
  query->direction = from_msg(msg.direction());
  query->max_range_m = msg.max_range();
  query->ignore_unknown = msg.ignore_unknown();
}

void from_msg(const rgbd_msg::MapRequest& msg, BoxQuery* query) {
  query->min = from_msg(msg.box_min());
  query->max = from_msg(msg.box_max());
  query->want_occupied_centres = msg.include_voxels();
  query->max_centres = msg.max_voxels();
}

void from_msg(const rgbd_msg::MapRequest& msg, ElevationQuery* query) {
  query->min_xy = {msg.box_min().x(), msg.box_min().y()};
  query->max_xy = {msg.box_max().x(), msg.box_max().y()};
  query->z_min = msg.box_min().z();
  query->z_max = msg.box_max().z();
  query->cell_size_m = msg.cell_size();
}

void from_msg(const rgbd_msg::MapRequest& msg, StepHeightQuery* query) {
  from_msg(msg, static_cast<ElevationQuery*>(query));
}

// --- replies -------------------------------------------------------------------

void set_version(const MapVersion& version, double resolution_m, const std::string& frame_id,
                 rgbd_msg::MapReply* reply) {
  reply->map_version(version.map_version);
  reply->graph_version(version.graph_version);
  reply->resolution(resolution_m);
  reply->frame_id(frame_id);
}

void to_msg(const PointsAnswer& answer, rgbd_msg::MapReply* reply) {
  set_version(answer.version, answer.resolution_m, answer.frame_id, reply);
  reply->points().clear();
  reply->points().reserve(answer.points.size());
  for (const PointOccupancy& p : answer.points) {
    rgbd_msg::PointOccupancy m;
    m.state(to_msg(p.state));
    m.probability(p.probability);
    reply->points().push_back(m);
  }
}

void to_msg(const RayAnswer& answer, rgbd_msg::MapReply* reply) {
  set_version(answer.version, answer.resolution_m, answer.frame_id, reply);
  reply->ray_result(answer.outcome == RayOutcome::kHit     ? rgbd_msg::OCCUPANCY_OCCUPIED
                    : answer.outcome == RayOutcome::kNoHit ? rgbd_msg::OCCUPANCY_FREE
                                                           : rgbd_msg::OCCUPANCY_UNKNOWN);
  reply->ray_end(to_msg(answer.end));
  reply->ray_distance(answer.distance_m);
}

void to_msg(const BoxAnswer& answer, rgbd_msg::MapReply* reply) {
  set_version(answer.version, answer.resolution_m, answer.frame_id, reply);
  reply->occupied(answer.occupied);
  reply->free(answer.free);
  reply->unknown(answer.unknown);
  reply->voxels().clear();
  reply->voxels().reserve(answer.occupied_centres.size());
  for (const Eigen::Vector3d& c : answer.occupied_centres) reply->voxels().push_back(to_msg(c));
  reply->voxels_truncated(answer.centres_truncated);
}

void to_msg(const ElevationAnswer& answer, rgbd_msg::MapReply* reply) {
  set_version(answer.version, answer.resolution_m, answer.frame_id, reply);
  reply->grid_cols(static_cast<uint32_t>(answer.cols));
  reply->grid_rows(static_cast<uint32_t>(answer.rows));
  reply->grid_origin_x(answer.origin_xy.x());
  reply->grid_origin_y(answer.origin_xy.y());
  reply->grid_cell_size(answer.cell_size_m);
  reply->elevation().clear();
  reply->unknown_cells().clear();
  reply->elevation_bottom().clear();
  reply->occupied_voxels().clear();
  reply->top_support().clear();
  reply->elevation().reserve(answer.cells.size());
  reply->unknown_cells().reserve(answer.cells.size());
  reply->elevation_bottom().reserve(answer.cells.size());
  reply->occupied_voxels().reserve(answer.cells.size());
  reply->top_support().reserve(answer.cells.size());
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  for (const ElevationCell& c : answer.cells) {
    const bool occupied = c.state == Occupancy::kOccupied;
    reply->elevation().push_back(occupied ? c.top_z : kNaN);
    reply->unknown_cells().push_back(c.state == Occupancy::kUnknown ? 1 : 0);
    reply->elevation_bottom().push_back(occupied ? c.bottom_z : kNaN);
    reply->occupied_voxels().push_back(occupied ? c.occupied_voxels : 0);
    reply->top_support().push_back(occupied ? c.top_support : 0);
  }
}

void to_msg(const StepHeightAnswer& answer, rgbd_msg::MapReply* reply) {
  set_version(answer.version, answer.resolution_m, answer.frame_id, reply);
  reply->step_found(answer.found);
  reply->step_height(answer.step_m);
  reply->step_low(to_msg(answer.low));
  reply->step_high(to_msg(answer.high));
  reply->step_pairs(answer.pairs_compared);
}

void to_msg(MapBytes answer, rgbd_msg::MapReply* reply) {
  set_version(answer.version, answer.resolution_m, answer.frame_id, reply);
  reply->octomap(std::move(answer.bytes));
  reply->octomap_format(to_msg(answer.format));
}

void to_msg(const MapSummary& answer, rgbd_msg::MapReply* reply) {
  set_version(answer.version, answer.resolution_m, answer.frame_id, reply);
  reply->keyframes(answer.keyframes);
  reply->nodes(answer.tree_nodes);
  reply->memory_bytes(answer.memory_bytes);
  reply->reintegrations(answer.reintegrations);
}

namespace {

template <typename Answer>
void take_version(const rgbd_msg::MapReply& reply, Answer* answer) {
  answer->version.map_version = reply.map_version();
  answer->version.graph_version = reply.graph_version();
  answer->resolution_m = reply.resolution();
  answer->frame_id = reply.frame_id();
}

}  // namespace

Status from_msg(const rgbd_msg::MapReply& reply, PointsAnswer* answer) {
  take_version(reply, answer);
  answer->points.clear();
  answer->points.reserve(reply.points().size());
  for (const rgbd_msg::PointOccupancy& p : reply.points()) {
    auto state = occupancy_from_msg(p.state());
    if (!state) return Status::failure("points reply: " + state.error());
    answer->points.push_back({*state, p.probability()});
  }
  return Status::success();
}

Status from_msg(const rgbd_msg::MapReply& reply, RayAnswer* answer) {
  take_version(reply, answer);
  auto result = occupancy_from_msg(reply.ray_result());
  if (!result) return Status::failure("ray reply: " + result.error());
  answer->outcome = *result == Occupancy::kOccupied ? RayOutcome::kHit
                    : *result == Occupancy::kFree   ? RayOutcome::kNoHit
                                                    : RayOutcome::kUnknown;
  answer->end = from_msg(reply.ray_end());
  answer->distance_m = reply.ray_distance();
  return Status::success();
}

Status from_msg(const rgbd_msg::MapReply& reply, BoxAnswer* answer) {
  take_version(reply, answer);
  answer->occupied = reply.occupied();
  answer->free = reply.free();
  answer->unknown = reply.unknown();
  answer->occupied_centres.clear();
  answer->occupied_centres.reserve(reply.voxels().size());
  for (const rgbd_msg::Vec3& v : reply.voxels()) answer->occupied_centres.push_back(from_msg(v));
  answer->centres_truncated = reply.voxels_truncated();
  return Status::success();
}

Status from_msg(const rgbd_msg::MapReply& reply, ElevationAnswer* answer) {
  take_version(reply, answer);
  constexpr uint32_t kMaxInt = static_cast<uint32_t>(std::numeric_limits<int>::max());
  if (reply.grid_cols() > kMaxInt || reply.grid_rows() > kMaxInt)
    return Status::failure("elevation reply: grid of " + std::to_string(reply.grid_cols()) + " x " +
                           std::to_string(reply.grid_rows()) + " cells");
  const uint64_t cells = uint64_t{reply.grid_cols()} * reply.grid_rows();
  if (reply.elevation().size() != cells || reply.unknown_cells().size() != cells ||
      reply.elevation_bottom().size() != cells || reply.occupied_voxels().size() != cells ||
      reply.top_support().size() != cells)
    return Status::failure("elevation reply does not match its grid size");
  answer->cols = static_cast<int>(reply.grid_cols());
  answer->rows = static_cast<int>(reply.grid_rows());
  answer->cell_size_m = reply.grid_cell_size();
  answer->origin_xy = {reply.grid_origin_x(), reply.grid_origin_y()};
  answer->cells.assign(cells, ElevationCell{});
  for (size_t i = 0; i < cells; ++i) {
    ElevationCell& c = answer->cells[i];
    const float height = reply.elevation()[i];
    if (reply.unknown_cells()[i] != 0) {
      c.state = Occupancy::kUnknown;
    } else if (std::isnan(height)) {
      c.state = Occupancy::kFree;
    } else {
      c.state = Occupancy::kOccupied;
      c.top_z = height;
      c.bottom_z = reply.elevation_bottom()[i];
      c.occupied_voxels = reply.occupied_voxels()[i];
      c.top_support = reply.top_support()[i];
    }
  }
  return Status::success();
}

Status from_msg(const rgbd_msg::MapReply& reply, StepHeightAnswer* answer) {
  take_version(reply, answer);
  if (reply.step_found() != (reply.step_pairs() > 0))
    return Status::failure(reply.step_found()
                               ? std::string("step-height reply: a step without a pair compared")
                               : "step-height reply: " + std::to_string(reply.step_pairs()) +
                                     " pairs compared and no step");
  answer->found = reply.step_found();
  answer->step_m = reply.step_height();
  answer->low = from_msg(reply.step_low());
  answer->high = from_msg(reply.step_high());
  answer->pairs_compared = reply.step_pairs();
  return Status::success();
}

Status from_msg(rgbd_msg::MapReply&& reply, MapBytes* answer) {
  take_version(reply, answer);
  auto format = map_format_from_msg(reply.octomap_format());
  if (!format) return Status::failure("map reply: " + format.error());
  answer->format = *format;
  answer->bytes = std::move(reply.octomap());
  return Status::success();
}

Status from_msg(const rgbd_msg::MapReply& reply, MapSummary* answer) {
  take_version(reply, answer);
  answer->keyframes = reply.keyframes();
  answer->tree_nodes = reply.nodes();
  answer->memory_bytes = reply.memory_bytes();
  answer->reintegrations = reply.reintegrations();
  return Status::success();
}

}  // namespace rgbd::dds

#include "map_server/dds/map_service.hpp"

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>

namespace rgbd::map {

namespace {

Eigen::Vector3d from_vec(const rgbd_msg::Vec3& v) {
  return {v.x(), v.y(), v.z()};
}

rgbd_msg::Vec3 to_vec(const Eigen::Vector3d& v) {
  rgbd_msg::Vec3 m;
  m.x(v.x());
  m.y(v.y());
  m.z(v.z());
  return m;
}

rgbd_msg::Occupancy to_msg(Occupancy o) {
  switch (o) {
    case Occupancy::kFree:
      return rgbd_msg::OCCUPANCY_FREE;
    case Occupancy::kOccupied:
      return rgbd_msg::OCCUPANCY_OCCUPIED;
    case Occupancy::kUnknown:
      break;
  }
  return rgbd_msg::OCCUPANCY_UNKNOWN;
}

void set_version(rgbd_msg::MapReply* reply, const MapVersion& v) {
  reply->map_version(v.map_version);
  reply->graph_version(v.graph_version);
}

// A file name without folders, so that it stays inside map_dir.
Result<std::string> save_target(const SaveRules& rules, const std::string& name) {
  using R = Result<std::string>;
  if (rules.map_dir.empty()) return R::failure("this server does not save on request (no map dir)");
  const std::filesystem::path p(name);
  if (name.empty() || p.has_parent_path() || p.is_absolute() || name == "." || name == "..") {
    return R::failure("save takes a file name inside the server's map dir, not a path: '" + name +
                      "'");
  }
  const std::string ext = p.extension().string();
  if (ext != ".bt" && ext != ".ot") return R::failure("save needs a .bt or .ot file name");
  return (std::filesystem::path(rules.map_dir) / p).string();
}

template <typename T>
bool fail_if(const Result<T>& r, rgbd_msg::MapReply* reply) {
  if (r) return false;
  reply->ok(false);
  reply->error(r.error());
  return true;
}

}  // namespace

const char* query_name(rgbd_msg::MapQueryType type) {
  switch (type) {
    case rgbd_msg::MAP_QUERY_POINTS:
      return "points";
    case rgbd_msg::MAP_QUERY_RAY:
      return "ray";
    case rgbd_msg::MAP_QUERY_BOX:
      return "box";
    case rgbd_msg::MAP_QUERY_ELEVATION:
      return "elevation";
    case rgbd_msg::MAP_QUERY_FULL_MAP:
      return "full_map";
    case rgbd_msg::MAP_QUERY_STATS:
      return "stats";
    case rgbd_msg::MAP_QUERY_SAVE:
      return "save";
  }
  return "unknown";
}

rgbd_msg::MapReply answer_request(const OccupancyMap& map, const rgbd_msg::MapRequest& request,
                                  const SaveRules& save_rules, ServiceCounters* counters) {
  rgbd_msg::MapReply reply;
  reply.client_id(request.client_id());
  reply.request_id(request.request_id());
  reply.type(request.type());
  reply.ok(true);
  reply.resolution(map.config().tree.resolution_m);
  set_version(&reply, map.version());
  if (counters) ++counters->requests;

  switch (request.type()) {
    case rgbd_msg::MAP_QUERY_POINTS: {
      PointsQuery q;
      q.points.reserve(request.points().size());
      for (const auto& p : request.points()) q.points.push_back(from_vec(p));
      auto a = map.query_points(q);
      if (fail_if(a, &reply)) break;
      set_version(&reply, a->version);
      reply.points().reserve(a->points.size());
      for (const auto& p : a->points) {
        rgbd_msg::PointOccupancy m;
        m.state(to_msg(p.state));
        m.probability(p.probability);
        reply.points().push_back(m);
      }
      break;
    }
    case rgbd_msg::MAP_QUERY_RAY: {
      RayQuery q;
      q.origin = from_vec(request.origin());
      q.direction = from_vec(request.direction());
      // Non-positive means "the server's limit"; NaN falls through to validation.
      q.max_range_m =
          request.max_range() <= 0.0 ? map.config().limits.max_ray_range_m : request.max_range();
      auto a = map.cast_ray(q);
      if (fail_if(a, &reply)) break;
      set_version(&reply, a->version);
      reply.ray_result(a->outcome == RayOutcome::kHit     ? rgbd_msg::OCCUPANCY_OCCUPIED
                       : a->outcome == RayOutcome::kNoHit ? rgbd_msg::OCCUPANCY_FREE
                                                          : rgbd_msg::OCCUPANCY_UNKNOWN);
      reply.ray_end(to_vec(a->end));
      reply.ray_distance(a->distance_m);
      break;
    }
    case rgbd_msg::MAP_QUERY_BOX: {
      BoxQuery q;
      q.min = from_vec(request.box_min());
      q.max = from_vec(request.box_max());
      q.want_occupied_centres = request.include_voxels();
      q.max_centres = request.max_voxels();
      auto a = map.query_box(q);
      if (fail_if(a, &reply)) break;
      set_version(&reply, a->version);
      reply.occupied(a->occupied);
      reply.free(a->free);
      reply.unknown(a->unknown);
      reply.voxels().reserve(a->occupied_centres.size());
      for (const auto& c : a->occupied_centres) reply.voxels().push_back(to_vec(c));
      reply.voxels_truncated(a->centres_truncated);
      break;
    }
    case rgbd_msg::MAP_QUERY_ELEVATION: {
      ElevationQuery q;
      q.min_xy = {request.box_min().x(), request.box_min().y()};
      q.max_xy = {request.box_max().x(), request.box_max().y()};
      q.z_min = request.box_min().z();
      q.z_max = request.box_max().z();
      q.cell_size_m = request.cell_size();
      auto a = map.elevation_grid(q);
      if (fail_if(a, &reply)) break;
      set_version(&reply, a->version);
      reply.grid_cols(static_cast<uint32_t>(a->cols));
      reply.grid_rows(static_cast<uint32_t>(a->rows));
      // The contract names cell centres; the core gives the grid's corner.
      reply.grid_origin_x(a->origin_xy.x() + 0.5 * a->cell_size_m);
      reply.grid_origin_y(a->origin_xy.y() + 0.5 * a->cell_size_m);
      reply.grid_cell_size(a->cell_size_m);
      reply.elevation().reserve(a->cells.size());
      reply.unknown_cells().reserve(a->cells.size());
      for (const auto& c : a->cells) {
        reply.elevation().push_back(
            c.state == Occupancy::kOccupied ? c.top_z : std::numeric_limits<float>::quiet_NaN());
        reply.unknown_cells().push_back(c.state == Occupancy::kUnknown ? 1 : 0);
      }
      break;
    }
    case rgbd_msg::MAP_QUERY_FULL_MAP: {
      auto a = map.map_bytes(MapFormat::kBinary);
      if (fail_if(a, &reply)) break;
      set_version(&reply, a->version);
      reply.octomap(std::move(a->bytes));
      break;
    }
    case rgbd_msg::MAP_QUERY_STATS: {
      const MapStats s = map.stats();
      set_version(&reply, s.version);
      reply.keyframes(s.keyframes);
      reply.nodes(s.tree_nodes);
      reply.memory_bytes(s.tree_memory_bytes + s.cloud_memory_bytes);
      reply.reintegrations(s.reintegrations_completed);
      break;
    }
    case rgbd_msg::MAP_QUERY_SAVE: {
      auto target = save_target(save_rules, request.path());
      if (fail_if(target, &reply)) break;
      const MapVersion before = map.version();
      if (Status saved = map.save(*target); !saved) {
        reply.ok(false);
        reply.error(saved.error());
        break;
      }
      set_version(&reply, before);
      reply.saved_path(*target);
      break;
    }
    default:
      reply.ok(false);
      reply.error("unknown request type " + std::to_string(static_cast<int>(request.type())));
      break;
  }
  if (counters) {
    if (reply.ok()) {
      ++counters->answered;
    } else {
      ++counters->refused[query_name(request.type())];
    }
  }
  return reply;
}

}  // namespace rgbd::map

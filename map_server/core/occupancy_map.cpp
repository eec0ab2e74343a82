#include "map_server/core/occupancy_map.hpp"

#include <set>
#include <string>
#include <utility>

#include <octomap/OcTree.h>

#include "map_server/core/integration_worker.hpp"
#include "map_server/core/map_files.hpp"
#include "map_server/core/persistence.hpp"
#include "map_server/core/tree_pair.hpp"
#include "map_server/core/tree_queries.hpp"

namespace rgbd::map {

namespace {

// A pose must be a finite rigid transform whose rays stay inside the tree.
Status check_pose(const Pose& T, double max_abs_translation) {
  if (!T.matrix().allFinite()) return Status::failure("pose is not finite");
  const Eigen::Matrix3d R = T.linear();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-3 || R.determinant() < 0.0)
    return Status::failure("pose rotation is not a rotation matrix");
  if (T.translation().cwiseAbs().maxCoeff() > max_abs_translation)
    return Status::failure("pose translation lies outside the map's extent (+-" +
                           std::to_string(max_abs_translation) + " m)");
  return Status::success();
}

}  // namespace

// The map is three parts (map_server/core/README.md): the tree pair (the
// published tree and its twin, read by queries), the integration worker
// (the one writer, with its bounded queue) and persistence (files). This
// facade validates what comes in, packs clouds on the caller's thread and
// answers queries from the tree pair. It holds no lock of its own.
struct OccupancyMap::Impl {
  explicit Impl(const MapConfig& c)
      : config(c),
        // The tree spans +-32768 voxels; a camera must stay far enough inside
        // for all its rays (and a query's one voxel of slack) to fit.
        max_abs_translation(32768.0 * c.tree.resolution_m - c.sensor.max_range_m -
                            4.0 * c.tree.resolution_m),
        trees(c),
        worker(c, trees) {}

  template <typename Answer, typename Ask>
  Result<Answer> query(Ask&& ask) const {
    return trees.read([&](const octomap::OcTree& tree, const MapVersion& v) {
      Result<Answer> answer = ask(tree);
      if (answer) {
        answer->version = v;
        answer->resolution_m = config.tree.resolution_m;
        answer->frame_id = config.frame_id;
      }
      return answer;
    });
  }

  const MapConfig config;
  const double max_abs_translation;
  detail::TreePair trees;            // before the worker, which writes it
  detail::IntegrationWorker worker;  // destroyed first: stops, then the last autosave
};

// --- OccupancyMap -------------------------------------------------------------

OccupancyMap::OccupancyMap(const MapConfig& config) : impl_(std::make_unique<Impl>(config)) {}
OccupancyMap::~OccupancyMap() = default;

const MapConfig& OccupancyMap::config() const {
  return impl_->config;
}

Status OccupancyMap::insert_keyframe(int64_t id, const KeyframeCloud& cloud,
                                     const Pose& T_world_cam) {
  const std::string which = "keyframe " + std::to_string(id) + ": ";
  const auto reject = [&](const std::string& reason) {
    impl_->worker.count_rejected_keyframe();
    return Status::failure(which + reason);
  };
  if (Status s = check_pose(T_world_cam, impl_->max_abs_translation); !s) return reject(s.error());
  for (const Eigen::Vector3f& p : cloud.points)
    if (!p.allFinite()) return reject("cloud has non-finite points");
  if (!cloud.colors.empty() && cloud.colors.size() != cloud.points.size())
    return reject("cloud has " + std::to_string(cloud.colors.size()) + " colours for " +
                  std::to_string(cloud.points.size()) + " points");
  // Packed here, on the caller's thread; the worker may make it wait for
  // room in its queue.
  if (Status s = impl_->worker.submit_keyframe(id, detail::pack(cloud), T_world_cam); !s)
    return Status::failure(which + s.error());
  return Status::success();
}

Status OccupancyMap::insert_keyframe(const KeyframeRecord& record) {
  auto cloud = make_keyframe_cloud(record.frame, impl_->config.sensor);
  if (!cloud) {
    impl_->worker.count_rejected_keyframe();
    return Status::failure("keyframe " + std::to_string(record.id) + ": " + cloud.error());
  }
  return insert_keyframe(record.id, *cloud, record.T_world_cam);
}

Status OccupancyMap::apply_graph(const GraphRecord& graph) {
  const std::string which = "graph " + std::to_string(graph.version) + ": ";
  impl_->worker.count_received_graph();
  std::set<int64_t> ids;
  for (const KeyframePoseRecord& k : graph.keyframes) {
    if (Status s = check_pose(k.T_world_cam, impl_->max_abs_translation); !s)
      return Status::failure(which + "keyframe " + std::to_string(k.keyframe_id) + ": " +
                             s.error());
    if (!ids.insert(k.keyframe_id).second)
      return Status::failure(which + "keyframe " + std::to_string(k.keyframe_id) +
                             " appears twice");
  }
  return impl_->worker.submit_graph(graph);
}

bool OccupancyMap::wait_idle(double timeout_s) const {
  return impl_->worker.wait_idle(timeout_s);
}

Result<PointsAnswer> OccupancyMap::query_points(const PointsQuery& query) const {
  return impl_->query<PointsAnswer>([&](const octomap::OcTree& tree) {
    return detail::query_points(tree, impl_->config.limits, query);
  });
}

Result<RayAnswer> OccupancyMap::cast_ray(const RayQuery& query) const {
  return impl_->query<RayAnswer>([&](const octomap::OcTree& tree) {
    return detail::cast_ray(tree, impl_->config.limits, query);
  });
}

Result<BoxAnswer> OccupancyMap::query_box(const BoxQuery& query) const {
  return impl_->query<BoxAnswer>([&](const octomap::OcTree& tree) {
    return detail::query_box(tree, impl_->config.limits, query);
  });
}

Result<ElevationAnswer> OccupancyMap::elevation_grid(const ElevationQuery& query) const {
  return impl_->query<ElevationAnswer>([&](const octomap::OcTree& tree) {
    return detail::elevation_grid(tree, impl_->config.limits, query);
  });
}

Result<StepHeightAnswer> OccupancyMap::step_height(const StepHeightQuery& query) const {
  return impl_->query<StepHeightAnswer>([&](const octomap::OcTree& tree) {
    return detail::step_height(tree, impl_->config.limits, query);
  });
}

Result<MapBytes> OccupancyMap::map_bytes(MapFormat format) const {
  return impl_->query<MapBytes>([&](const octomap::OcTree& tree) {
    auto bytes = detail::serialize_tree(tree, format);
    if (!bytes) return Result<MapBytes>::failure(bytes.error());
    MapBytes out;
    out.format = format;
    out.bytes.assign(bytes->begin(), bytes->end());
    return Result<MapBytes>(std::move(out));
  });
}

MapVersion OccupancyMap::version() const {
  return impl_->trees.version();
}

MapStats OccupancyMap::stats() const {
  MapStats s = impl_->worker.stats();
  const detail::TreePair::Size size = impl_->trees.size();
  s.version = size.version;  // the version the sizes belong to
  s.tree_nodes = size.nodes;
  s.tree_memory_bytes = size.memory_bytes;
  s.total_memory_bytes += 2 * size.memory_bytes;
  return s;
}

Result<MapSummary> OccupancyMap::summary() const {
  const MapStats s = stats();
  MapSummary out;
  out.version = s.version;
  out.resolution_m = s.resolution_m;
  out.frame_id = impl_->config.frame_id;
  out.keyframes = s.keyframes;
  out.tree_nodes = s.tree_nodes;
  out.memory_bytes = s.tree_memory_bytes + s.cloud_memory_bytes;
  out.reintegrations = s.reintegrations_completed;
  return out;
}

Status OccupancyMap::save(const std::string& path) const {
  return detail::save_published(impl_->trees, path);
}

Status OccupancyMap::load(const std::string& path) {
  auto state = detail::read_map_for_load(path, impl_->config);
  if (!state) return Status::failure(state.error());
  return impl_->worker.replace(std::move(*state));
}

Status OccupancyMap::resume(const std::string& state_path) {
  auto state = detail::read_resume_state(state_path, impl_->config);
  if (!state) return Status::failure(state.error());
  return impl_->worker.replace(std::move(*state));
}

std::string OccupancyMap::resume_state_path(const std::string& autosave_path) {
  return detail::resume_state_path(autosave_path);
}

void OccupancyMap::read_tree(
    const std::function<void(const octomap::OcTree&, const MapVersion&)>& visit) const {
  impl_->trees.read([&](const octomap::OcTree& tree, const MapVersion& v) {
    visit(tree, v);
    return 0;
  });
}

}  // namespace rgbd::map

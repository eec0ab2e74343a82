#include "map_server/core/update_policy.hpp"

#include <algorithm>
#include <utility>

#include "map_server/core/occupancy_map.hpp"
#include "map_server/core/voxel_delta.hpp"

namespace rgbd::map {

UpdatePolicy::UpdatePolicy(const MapConfig::Updates& config, double resolution_m)
    : config_(config), resolution_m_(resolution_m) {
  config_.snapshot_every = std::max(1, config_.snapshot_every);
}

bool UpdatePolicy::due(Clock::time_point now) {
  const auto period = std::chrono::duration<double>(config_.period_s);
  if (last_due_ && now - *last_due_ < period) return false;
  last_due_ = now;
  return true;
}

bool UpdatePolicy::changed(uint64_t map_version) const {
  return sequence_ == 0 || map_version != map_version_;
}

MapUpdateRecord UpdatePolicy::next(const MapVersion& version, std::vector<uint64_t> leaves) {
  MapUpdateRecord r;
  r.sequence = sequence_ + 1;
  const bool snapshot =
      force_snapshot_ || (r.sequence - 1) % static_cast<uint64_t>(config_.snapshot_every) == 0;
  r.kind = snapshot ? MapUpdateKind::kSnapshot : MapUpdateKind::kDelta;
  r.from_map_version = map_version_;
  r.map_version = version.map_version;
  r.graph_version = version.graph_version;
  r.resolution = resolution_m_;
  r.occupied_total = leaves.size();
  if (snapshot) {
    r.added = leaves;
  } else {
    VoxelDelta d = diff_voxels(leaves_, leaves);
    r.added = std::move(d.added);
    r.removed = std::move(d.removed);
  }
  sequence_ = r.sequence;
  map_version_ = r.map_version;
  leaves_ = std::move(leaves);
  force_snapshot_ = false;
  return r;
}

void UpdatePolicy::sent(bool ok) {
  if (!ok) force_snapshot_ = true;
}

std::optional<MapUpdateRecord> UpdatePolicy::next(const OccupancyMap& map) {
  std::vector<uint64_t> leaves;
  MapVersion version;
  bool wanted = false;
  // The tree is held only while its leaves are copied: the worker's next
  // publication waits for read_tree.
  map.read_tree([&](const octomap::OcTree& tree, const MapVersion& v) {
    version = v;
    if (!changed(v.map_version)) return;
    wanted = true;
    collect_occupied_leaves(tree, leaves);
  });
  if (!wanted) return std::nullopt;
  std::sort(leaves.begin(), leaves.end());
  return next(version, std::move(leaves));
}

}  // namespace rgbd::map

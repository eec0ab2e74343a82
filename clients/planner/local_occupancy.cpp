#include "clients/planner/local_occupancy.hpp"

#include <cmath>
#include <string>

#include "common/voxel_key.hpp"

namespace rgbd::planner {

VoxelChange LocalOccupancy::apply(const MapUpdateRecord& update) {
  VoxelChange change = mirror_.apply(update);
  if (change.outcome != VoxelChange::kApplied) return change;
  if (change.reset) {
    leaves_.clear();
    per_depth_.fill(0);
    leaves_.reserve(change.added.size());
  }
  for (uint64_t k : change.removed) remove(k);
  for (uint64_t k : change.added) add(k);
  return change;
}

MapVersion LocalOccupancy::version() const {
  MapVersion v;
  v.map_version = mirror_.version();
  v.graph_version = mirror_.graph_version();
  return v;
}

void LocalOccupancy::add(uint64_t packed) {
  if (leaves_.insert(packed).second) ++per_depth_[unpack_voxel_key(packed).depth];
}

void LocalOccupancy::remove(uint64_t packed) {
  if (leaves_.erase(packed) > 0) --per_depth_[unpack_voxel_key(packed).depth];
}

// The key as OcTree::coordToKeyChecked computes it (floor of coordinate
// times 1 / resolution, plus the origin key), so a point on a voxel face
// falls in the same voxel as on the server.
bool LocalOccupancy::lookup(const Eigen::Vector3d& point, double key_factor) const {
  uint32_t key[3];
  for (int a = 0; a < 3; ++a) {
    const int scaled =
        static_cast<int>(std::floor(key_factor * point[a])) + static_cast<int>(kVoxelKeyOrigin);
    if (scaled < 0 || static_cast<unsigned>(scaled) >= 2 * kVoxelKeyOrigin) return false;
    key[a] = static_cast<uint32_t>(scaled);
  }
  for (int depth = kVoxelTreeDepth; depth >= 1; --depth) {
    if (per_depth_[static_cast<size_t>(depth)] == 0) continue;
    const uint32_t low = (1u << (kVoxelTreeDepth - depth)) - 1u;
    VoxelLeaf leaf;
    leaf.x = static_cast<uint16_t>(key[0] & ~low);
    leaf.y = static_cast<uint16_t>(key[1] & ~low);
    leaf.z = static_cast<uint16_t>(key[2] & ~low);
    leaf.depth = static_cast<uint8_t>(depth);
    if (leaves_.count(pack_voxel_key(leaf)) > 0) return true;
  }
  return false;
}

Result<OccupiedAnswer> LocalOccupancy::occupied(const std::vector<Eigen::Vector3d>& points) const {
  using R = Result<OccupiedAnswer>;
  if (!mirror_.in_sync()) {
    return R::failure(mirror_.counters().snapshots == 0
                          ? "local occupancy: no map snapshot received yet"
                          : "local occupancy: out of step with the map server since a missed "
                            "update; waits for the next snapshot");
  }
  for (size_t i = 0; i < points.size(); ++i)
    if (!points[i].allFinite())
      return R::failure("local occupancy: point " + std::to_string(i) + " is not finite");
  OccupiedAnswer answer;
  answer.version = version();
  answer.resolution_m = mirror_.resolution();
  answer.occupied.resize(points.size(), 0);
  const double key_factor = 1.0 / mirror_.resolution();
  for (size_t i = 0; i < points.size(); ++i)
    answer.occupied[i] = lookup(points[i], key_factor) ? 1 : 0;
  return answer;
}

}  // namespace rgbd::planner

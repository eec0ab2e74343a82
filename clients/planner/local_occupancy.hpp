#pragma once

#include <array>
#include <cstdint>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>

#include "common/map_query.hpp"
#include "common/map_update.hpp"
#include "common/result.hpp"

namespace rgbd::planner {

// Whether points lie in occupied voxels, as the map server's points query
// says (state == kOccupied), at the map version the answer names.
struct OccupiedAnswer {
  MapVersion version;
  double resolution_m = 0.0;
  std::vector<uint8_t> occupied;  // parallel to the points: 1 occupied, 0 free or unknown
};

// A planner's own copy of the map server's occupied leaves, kept from
// map/updates (a VoxelMirror: the first snapshot brings it in sync, in-order
// deltas keep it so, a gap drops it out until the next snapshot), indexed
// for point checks that never cross the wire. For the map version it holds
// it answers as the server's points query does: a point is occupied when
// the leaf holding it (found as OcTree::coordToKeyChecked finds the key,
// then at each depth a pruned leaf may have) is an occupied leaf of that
// version. It cannot tell free from unknown space: map/updates carries the
// occupied leaves only. DDS-free; not thread-safe (OccupancyMirror locks).
class LocalOccupancy {
 public:
  // Applies one update; what it did (VoxelMirror's outcome and reason).
  VoxelChange apply(const MapUpdateRecord& update);

  // Fails while out of sync (before the first snapshot, after a gap), and
  // for a point that is not finite (as the server refuses it).
  Result<OccupiedAnswer> occupied(const std::vector<Eigen::Vector3d>& points) const;

  bool in_sync() const { return mirror_.in_sync(); }
  MapVersion version() const;
  size_t occupied_leaves() const { return leaves_.size(); }
  const VoxelMirrorCounters& counters() const { return mirror_.counters(); }

 private:
  bool lookup(const Eigen::Vector3d& point, double key_factor) const;
  void add(uint64_t packed);
  void remove(uint64_t packed);

  VoxelMirror mirror_;
  std::unordered_set<uint64_t> leaves_;  // packed keys (common/voxel_key.hpp)
  // Leaves per depth, so a lookup tries only the depths that occur.
  std::array<uint64_t, 17> per_depth_{};
};

}  // namespace rgbd::planner

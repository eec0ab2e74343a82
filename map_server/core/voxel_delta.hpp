#pragma once

// The occupied leaves of a tree as packed keys (common/voxel_key.hpp) and
// their differences, for map/updates. Public header: OctoMap stays forward
// declared, as in occupancy_map.hpp.

#include <cstdint>
#include <vector>

namespace octomap {
class OcTree;
}

namespace rgbd::map {

// Every leaf with tree.isNodeOccupied, packed (key of its minimum corner and
// its depth 1..16, so a pruned block is one coarser key), sorted ascending,
// without duplicates. Const OcTree access only: any thread while nobody
// modifies the tree (e.g. inside OccupancyMap::read_tree).
std::vector<uint64_t> occupied_leaves(const octomap::OcTree& tree);

// The same keys in the tree's iteration order, appended to `out` (cleared
// first). The only part that needs the tree: a caller holding the tree on
// behalf of others (read_tree) takes this and sorts once it let go.
void collect_occupied_leaves(const octomap::OcTree& tree, std::vector<uint64_t>& out);

struct VoxelDelta {
  std::vector<uint64_t> added;    // sorted ascending
  std::vector<uint64_t> removed;  // sorted ascending
};

// What turns `before` into `after` (both sorted ascending, no duplicates).
VoxelDelta diff_voxels(const std::vector<uint64_t>& before, const std::vector<uint64_t>& after);

// set := (set \ removed) U added; set stays sorted. Keys removed that are
// absent, or added that are present, are tolerated (set semantics).
void apply_voxel_delta(std::vector<uint64_t>& set, const VoxelDelta& delta);

}  // namespace rgbd::map

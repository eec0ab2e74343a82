#include "map_server/core/voxel_delta.hpp"

#include <algorithm>
#include <iterator>
#include <utility>

#include <octomap/OcTree.h>

#include "common/voxel_key.hpp"

namespace rgbd::map {

void collect_occupied_leaves(const octomap::OcTree& tree, std::vector<uint64_t>& out) {
  out.clear();
  // Occupied leaves are usually a small share of all leaves; reserving for
  // every leaf would overshoot by far, so let the vector grow.
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    // getKey() is the leaf's centre key at its depth; the contract wants the
    // minimum corner, i.e. the bits below the depth cleared.
    const octomap::OcTreeKey k = it.getIndexKey();
    VoxelLeaf leaf;
    leaf.x = k[0];
    leaf.y = k[1];
    leaf.z = k[2];
    leaf.depth = static_cast<uint8_t>(it.getDepth());
    out.push_back(pack_voxel_key(leaf));
  }
}

std::vector<uint64_t> occupied_leaves(const octomap::OcTree& tree) {
  std::vector<uint64_t> keys;
  collect_occupied_leaves(tree, keys);
  std::sort(keys.begin(), keys.end());
  // Leaves of one tree never overlap; this only guards the contract.
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

VoxelDelta diff_voxels(const std::vector<uint64_t>& before, const std::vector<uint64_t>& after) {
  VoxelDelta d;
  std::set_difference(after.begin(), after.end(), before.begin(), before.end(),
                      std::back_inserter(d.added));
  std::set_difference(before.begin(), before.end(), after.begin(), after.end(),
                      std::back_inserter(d.removed));
  return d;
}

void apply_voxel_delta(std::vector<uint64_t>& set, const VoxelDelta& delta) {
  std::vector<uint64_t> kept;
  kept.reserve(set.size());
  std::set_difference(set.begin(), set.end(), delta.removed.begin(), delta.removed.end(),
                      std::back_inserter(kept));
  std::vector<uint64_t> out;
  out.reserve(kept.size() + delta.added.size());
  std::set_union(kept.begin(), kept.end(), delta.added.begin(), delta.added.end(),
                 std::back_inserter(out));
  set = std::move(out);
}

}  // namespace rgbd::map

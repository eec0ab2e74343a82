// occupied_leaves against OctoMap's own view of the same tree, pruned blocks
// as coarser keys, and diff/apply round trips.

#include "map_server/core/voxel_delta.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <vector>

#include <octomap/OcTree.h>

#include "common/voxel_key.hpp"
#include "tests/unit/map_server/core/map_test_scene.hpp"

namespace rgbd::map {
namespace {

std::vector<uint64_t> leaves_of(const OccupancyMap& map) {
  std::vector<uint64_t> keys;
  map.read_tree(
      [&](const octomap::OcTree& tree, const MapVersion&) { keys = occupied_leaves(tree); });
  return keys;
}

// The reference: every node the tree iterator visits that has no children
// and is occupied, its key derived from its centre coordinate and size (not
// from the iterator's key, which occupied_leaves uses).
std::set<uint64_t> brute_force_leaves(const octomap::OcTree& tree, size_t* coarse) {
  std::set<uint64_t> keys;
  const double res = tree.getResolution();
  for (auto it = tree.begin_tree(), end = tree.end_tree(); it != end; ++it) {
    if (tree.nodeHasChildren(&*it) || !tree.isNodeOccupied(*it)) continue;
    const unsigned depth = it.getDepth();
    const octomap::point3d c = it.getCoordinate();
    const double half = 0.5 * it.getSize();
    // Minimum corner's voxel, by coordinates: centre of its first voxel.
    const octomap::OcTreeKey k = tree.coordToKey(c.x() - half + 0.5 * res, c.y() - half + 0.5 * res,
                                                 c.z() - half + 0.5 * res);
    VoxelLeaf leaf;
    leaf.x = k[0];
    leaf.y = k[1];
    leaf.z = k[2];
    leaf.depth = static_cast<uint8_t>(depth);
    EXPECT_TRUE(keys.insert(pack_voxel_key(leaf)).second) << "two leaves with one key";
    if (depth < 16) ++*coarse;
  }
  return keys;
}

TEST(VoxelDelta, OccupiedLeavesOfARealMapEqualOctoMapsOwnIteration) {
  auto map = test::map_with(4, test::test_config());
  size_t coarse = 0;
  size_t leaves_total = 0;
  std::set<uint64_t> expected;
  std::vector<uint64_t> keys;
  map->read_tree([&](const octomap::OcTree& tree, const MapVersion&) {
    keys = occupied_leaves(tree);
    expected = brute_force_leaves(tree, &coarse);
    leaves_total = tree.getNumLeafNodes();
    // Every key names an occupied node of exactly its depth.
    for (uint64_t packed : keys) {
      const VoxelLeaf leaf = unpack_voxel_key(packed);
      const octomap::OcTreeKey k(leaf.x, leaf.y, leaf.z);
      const octomap::OcTreeNode* node = tree.search(k, leaf.depth);
      ASSERT_NE(node, nullptr);
      EXPECT_TRUE(tree.isNodeOccupied(node));
      EXPECT_FALSE(tree.nodeHasChildren(node));
      // Where a viewer draws it is where OctoMap has it.
      const octomap::point3d c = tree.keyToCoord(k, leaf.depth);
      const Eigen::Vector3d centre = voxel_center(leaf, tree.getResolution());
      EXPECT_NEAR(centre.x(), c.x(), 1e-5);
      EXPECT_NEAR(centre.y(), c.y(), 1e-5);
      EXPECT_NEAR(centre.z(), c.z(), 1e-5);
    }
  });
  ASSERT_GT(keys.size(), 1000u);
  EXPECT_TRUE(std::is_sorted(keys.begin(), keys.end()));
  EXPECT_EQ(std::adjacent_find(keys.begin(), keys.end()), keys.end());
  for (uint64_t k : keys) EXPECT_TRUE(voxel_key_valid(k)) << k;
  EXPECT_EQ(keys, std::vector<uint64_t>(expected.begin(), expected.end()));
  std::printf(
      "desk scene, 4 keyframes at 5 cm: %zu occupied leaves (%zu coarser than a voxel) of "
      "%zu leaves\n",
      keys.size(), coarse, leaves_total);

  // The unsorted variant holds the same keys.
  std::vector<uint64_t> unsorted = {1, 2, 3};  // cleared first
  map->read_tree([&](const octomap::OcTree& tree, const MapVersion&) {
    collect_occupied_leaves(tree, unsorted);
  });
  std::sort(unsorted.begin(), unsorted.end());
  EXPECT_EQ(unsorted, keys);
}

TEST(VoxelDelta, APrunedBlockIsOneCoarserKeyCentredLikeOctoMap) {
  octomap::OcTree tree(0.05);
  // Saturate 8 voxels of a depth-15 block at clamping_max: identical
  // children, so updateNode prunes them into their parent.
  auto fill = [&](const octomap::OcTreeKey& min_corner, int edge) {
    for (int i = 0; i < 10; ++i)
      for (int dx = 0; dx < edge; ++dx)
        for (int dy = 0; dy < edge; ++dy)
          for (int dz = 0; dz < edge; ++dz)
            tree.updateNode(
                octomap::OcTreeKey(min_corner[0] + dx, min_corner[1] + dy, min_corner[2] + dz),
                true);
  };
  const octomap::OcTreeKey block15(32768 + 10, 32768 - 6, 32768 + 40);    // low bit clear
  const octomap::OcTreeKey block14(32768 - 20, 32768 + 100, 32768 - 64);  // low 2 bits clear
  const octomap::OcTreeKey single(32768 + 301, 32768 + 7, 32768 - 3);     // odd: no block
  fill(block15, 2);
  fill(block14, 4);
  fill(single, 1);
  const std::vector<uint64_t> keys = occupied_leaves(tree);
  ASSERT_EQ(keys.size(), 3u);

  std::vector<VoxelLeaf> leaves;
  for (uint64_t k : keys) leaves.push_back(unpack_voxel_key(k));
  // Sorted by depth first.
  EXPECT_EQ(leaves[0].depth, 14);
  EXPECT_EQ(leaves[1].depth, 15);
  EXPECT_EQ(leaves[2].depth, 16);
  const octomap::OcTreeKey expected_keys[] = {block14, block15, single};
  for (size_t i = 0; i < 3; ++i) {
    const VoxelLeaf& leaf = leaves[i];
    EXPECT_EQ(leaf.x, expected_keys[i][0]);
    EXPECT_EQ(leaf.y, expected_keys[i][1]);
    EXPECT_EQ(leaf.z, expected_keys[i][2]);
    const octomap::point3d c =
        tree.keyToCoord(octomap::OcTreeKey(leaf.x, leaf.y, leaf.z), leaf.depth);
    const Eigen::Vector3d centre = voxel_center(leaf, tree.getResolution());
    EXPECT_NEAR(centre.x(), c.x(), 1e-6);
    EXPECT_NEAR(centre.y(), c.y(), 1e-6);
    EXPECT_NEAR(centre.z(), c.z(), 1e-6);
    EXPECT_NEAR(voxel_size(leaf, tree.getResolution()), tree.getNodeSize(leaf.depth), 1e-12);
  }

  // One child freed: the block expands again into 7 voxels of depth 16.
  for (int i = 0; i < 20; ++i) tree.updateNode(block15, false);
  const std::vector<uint64_t> after = occupied_leaves(tree);
  EXPECT_EQ(after.size(), 1u + 7u + 1u);
  const VoxelDelta d = diff_voxels(keys, after);
  EXPECT_EQ(d.removed, std::vector<uint64_t>{keys[1]});
  EXPECT_EQ(d.added.size(), 7u);
}

std::vector<uint64_t> random_set(std::mt19937_64& rng, size_t n) {
  std::set<uint64_t> s;
  std::uniform_int_distribution<uint16_t> k(32000, 33500);
  while (s.size() < n) s.insert(pack_voxel_key({k(rng), k(rng), k(rng), 16}));
  return {s.begin(), s.end()};
}

TEST(VoxelDelta, DiffAndApplyRoundTripExactly) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<uint64_t> a = random_set(rng, 500 + trial * 37);
    std::vector<uint64_t> b = random_set(rng, 300 + trial * 53);
    // Share part of the sets, so the diff is not everything.
    b.insert(b.end(), a.begin(), a.begin() + a.size() / 2);
    std::sort(b.begin(), b.end());
    b.erase(std::unique(b.begin(), b.end()), b.end());

    const VoxelDelta d = diff_voxels(a, b);
    EXPECT_TRUE(std::is_sorted(d.added.begin(), d.added.end()));
    EXPECT_TRUE(std::is_sorted(d.removed.begin(), d.removed.end()));
    std::vector<uint64_t> x = a;
    apply_voxel_delta(x, d);
    EXPECT_EQ(x, b);
    const VoxelDelta back = diff_voxels(b, a);
    EXPECT_EQ(back.added, d.removed);
    EXPECT_EQ(back.removed, d.added);
    apply_voxel_delta(x, back);
    EXPECT_EQ(x, a);
  }
  const std::vector<uint64_t> same = random_set(rng, 100);
  const VoxelDelta none = diff_voxels(same, same);
  EXPECT_TRUE(none.added.empty());
  EXPECT_TRUE(none.removed.empty());
  std::vector<uint64_t> empty;
  apply_voxel_delta(empty, diff_voxels({}, same));
  EXPECT_EQ(empty, same);
}

TEST(VoxelDelta, DiffOfTwoMapVersionsRebuildsTheNewer) {
  const std::vector<uint64_t> before = leaves_of(*test::map_with(2, test::test_config()));
  const std::vector<uint64_t> after = leaves_of(*test::map_with(5, test::test_config()));
  const VoxelDelta d = diff_voxels(before, after);
  EXPECT_FALSE(d.added.empty());
  std::vector<uint64_t> x = before;
  apply_voxel_delta(x, d);
  EXPECT_EQ(x, after);
  std::printf("2 -> 5 keyframes: %zu -> %zu leaves, +%zu -%zu\n", before.size(), after.size(),
              d.added.size(), d.removed.size());
}

}  // namespace
}  // namespace rgbd::map

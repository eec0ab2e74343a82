#include "map_server/core/key_update.hpp"

#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "map_server/core/keyframe_cloud.hpp"
#include "map_server/core/map_files.hpp"
#include "map_test_scene.hpp"

namespace rgbd::map::detail {
namespace {

std::string ot_bytes(const octomap::OcTree& tree) {
  std::ostringstream out;
  tree.write(out);
  return out.str();
}

octomap::Pointcloud world_cloud(size_t k, const MapConfig& config) {
  const auto& scene = test::desk_scene();
  auto cloud = make_keyframe_cloud(scene.keyframes[k].frame, config.sensor);
  EXPECT_TRUE(cloud.ok()) << cloud.error();
  octomap::Pointcloud out;
  for (const Eigen::Vector3f& p : cloud->points) {
    const Eigen::Vector3d w = scene.keyframes[k].T_world_cam * p.cast<double>();
    out.push_back(static_cast<float>(w.x()), static_cast<float>(w.y()), static_cast<float>(w.z()));
  }
  return out;
}

octomap::point3d origin_of(size_t k) {
  const Eigen::Vector3d t = test::desk_scene().keyframes[k].T_world_cam.translation();
  return octomap::point3d(static_cast<float>(t.x()), static_cast<float>(t.y()),
                          static_cast<float>(t.z()));
}

TEST(KeyUpdate, MortonCodesRoundTripAndOrderChildrenDepthFirst) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> key(0, 65535);
  for (int i = 0; i < 1000; ++i) {
    const octomap::OcTreeKey k(static_cast<octomap::key_type>(key(rng)),
                               static_cast<octomap::key_type>(key(rng)),
                               static_cast<octomap::key_type>(key(rng)));
    EXPECT_EQ(morton_decode(morton_encode(k)), k);
  }
  // The top three bits are the root's child index.
  const octomap::OcTreeKey k(0x8000, 0x0000, 0x8000);
  EXPECT_EQ(morton_encode(k) >> 45, octomap::computeChildIdx(k, 15));
}

// The sorted-key integration must give OctoMap's own tree, byte for byte:
// several overlapping scans (clamping and pruning happen), with and without
// discretization, with rays truncated at max range.
TEST(KeyUpdate, GivesTheTreeOfInsertPointCloud) {
  for (bool discretize : {true, false}) {
    MapConfig config = test::test_config();
    config.sensor.pixel_step = 4;
    config.sensor.max_range_m = 2.5;
    auto reference = make_tree(config);
    auto ours = make_tree(config);
    KeyUpdateBuilder builder(config.tree.resolution_m);
    KeyUpdate update;
    for (size_t k : {0, 1, 2, 0, 0, 3, 0}) {
      const octomap::Pointcloud points = world_cloud(k, config);
      reference->insertPointCloud(points, origin_of(k), config.sensor.max_range_m, false,
                                  discretize);
      builder.compute(points, origin_of(k), config.sensor.max_range_m, discretize, update);
      apply_key_update(*ours, update);
    }
    EXPECT_EQ(ours->size(), reference->size()) << "discretize " << discretize;
    EXPECT_TRUE(ot_bytes(*ours) == ot_bytes(*reference)) << "discretize " << discretize;
  }
}

TEST(KeyUpdate, MatchesComputeUpdateSets) {
  MapConfig config = test::test_config();
  config.sensor.pixel_step = 3;
  const octomap::Pointcloud points = world_cloud(1, config);
  octomap::OcTree geometry(config.tree.resolution_m);
  octomap::KeySet free_cells, occupied_cells;
  geometry.computeUpdate(points, origin_of(1), free_cells, occupied_cells, 3.0);
  KeyUpdateBuilder builder(config.tree.resolution_m);
  KeyUpdate update;
  builder.compute(points, origin_of(1), 3.0, false, update);
  ASSERT_EQ(update.free.size(), free_cells.size());
  ASSERT_EQ(update.occupied.size(), occupied_cells.size());
  for (uint64_t c : update.free) EXPECT_TRUE(free_cells.count(morton_decode(c)));
  for (uint64_t c : update.occupied) EXPECT_TRUE(occupied_cells.count(morton_decode(c)));
  EXPECT_TRUE(std::is_sorted(update.free.begin(), update.free.end()));
}

TEST(KeyUpdate, SkipsPointsOutsideTheTreeAndEmptyScans) {
  KeyUpdateBuilder builder(0.05);
  KeyUpdate update;
  octomap::Pointcloud points;
  points.push_back(1.0f, 0.0f, 0.0f);
  points.push_back(1e7f, 0.0f, 0.0f);  // beyond the +-1638 m of a 5 cm tree
  builder.compute(points, octomap::point3d(0, 0, 0), -1.0, true, update);
  EXPECT_EQ(update.occupied.size(), 1u);
  EXPECT_EQ(update.free.size(), 20u);  // 1 m of 5 cm voxels before the endpoint
  builder.compute(octomap::Pointcloud(), octomap::point3d(0, 0, 0), 4.0, true, update);
  EXPECT_EQ(update.size(), 0u);
  octomap::OcTree tree(0.05);
  apply_key_update(tree, update);
  EXPECT_EQ(tree.size(), 0u);
}

}  // namespace
}  // namespace rgbd::map::detail

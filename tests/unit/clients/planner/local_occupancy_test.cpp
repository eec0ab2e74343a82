// The planner's local occupancy (LocalOccupancy, fed with what the map
// server's UpdatePolicy publishes) answers as the map's own points query
// does, for the map version it holds: at every occupied leaf (pruned blocks
// too), at random points around the scene, and on voxel faces, where the
// key computation decides. Out of step (a missed delta) it refuses until the
// next snapshot.

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "clients/planner/local_occupancy.hpp"
#include "common/voxel_key.hpp"
#include "map_server/core/update_policy.hpp"
#include "map_server/core/voxel_delta.hpp"
#include "tests/unit/map_server/core/map_test_scene.hpp"

namespace rgbd::planner {
namespace {

// Points where the answers are worth comparing: every occupied leaf's centre
// and corners just inside it, random points around the scene, and points
// exactly on voxel faces.
std::vector<Eigen::Vector3d> probe_points(const map::OccupancyMap& map, uint32_t seed) {
  std::vector<Eigen::Vector3d> points;
  const double res = map.config().tree.resolution_m;
  map.read_tree([&](const octomap::OcTree& tree, const MapVersion&) {
    for (uint64_t packed : map::occupied_leaves(tree)) {
      const VoxelLeaf leaf = unpack_voxel_key(packed);
      const Eigen::Vector3d c = voxel_center(leaf, res);
      const double h = 0.5 * voxel_size(leaf, res) - 1e-6;
      points.push_back(c);
      points.push_back(c + Eigen::Vector3d(h, h, h));
      points.push_back(c - Eigen::Vector3d(h, h, h));
    }
  });
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::uniform_int_distribution<int> k(-40, 40);
  for (int i = 0; i < 20000; ++i) points.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < 5000; ++i) points.emplace_back(k(rng) * res, k(rng) * res, k(rng) * res);
  points.emplace_back(1e4, 0.0, 0.0);  // beyond the tree's extent
  return points;
}

// How many of `points` the mirror and the map disagree on; the map's points
// query counts a point as occupied when its state is kOccupied.
size_t disagreements(const LocalOccupancy& local, const map::OccupancyMap& map,
                     const std::vector<Eigen::Vector3d>& points, size_t* occupied) {
  auto mine = local.occupied(points);
  EXPECT_TRUE(mine.ok()) << mine.error();
  PointsQuery query;
  query.points = points;
  auto theirs = map.query_points(query);
  EXPECT_TRUE(theirs.ok()) << theirs.error();
  if (!mine || !theirs) return points.size();
  EXPECT_EQ(mine->version.map_version, theirs->version.map_version);
  size_t differ = 0;
  *occupied = 0;
  for (size_t i = 0; i < points.size(); ++i) {
    const bool server = theirs->points[i].state == Occupancy::kOccupied;
    *occupied += server ? 1 : 0;
    if (server != (mine->occupied[i] != 0)) ++differ;
  }
  return differ;
}

TEST(LocalOccupancy, AnswersAsTheMapsPointsQueryAfterEverySnapshotAndDelta) {
  const map::test::DeskScene& scene = map::test::desk_scene();
  map::OccupancyMap map(map::test::test_config());
  map::UpdatePolicy policy(map.config().updates, map.config().tree.resolution_m);
  LocalOccupancy local;
  EXPECT_FALSE(local.occupied({{0.0, 0.0, 0.0}}).ok()) << "no snapshot yet";

  auto first = policy.next(map);
  ASSERT_TRUE(first.has_value());
  policy.sent(true);
  ASSERT_EQ(local.apply(*first).outcome, VoxelChange::kApplied);
  size_t occupied = 0;
  for (size_t k = 0; k < scene.keyframes.size(); ++k) {
    ASSERT_TRUE(map.insert_keyframe(scene.keyframes[k]).ok());
    ASSERT_TRUE(map.wait_idle());
    auto update = policy.next(map);
    ASSERT_TRUE(update.has_value());
    policy.sent(true);
    const VoxelChange change = local.apply(*update);
    ASSERT_EQ(change.outcome, VoxelChange::kApplied) << change.reason;
    const auto points = probe_points(map, static_cast<uint32_t>(k + 1));
    EXPECT_EQ(disagreements(local, map, points, &occupied), 0u)
        << "after keyframe " << k << " (" << to_string(update->kind) << ")";
  }
  EXPECT_GT(occupied, 1000u) << "the scene must have occupied space to compare";
  EXPECT_GT(local.counters().deltas, 0u);
}

TEST(LocalOccupancy, AMissedDeltaRefusesAnswersUntilTheNextSnapshot) {
  const map::test::DeskScene& scene = map::test::desk_scene();
  ASSERT_GE(scene.keyframes.size(), 4u);
  map::OccupancyMap map(map::test::test_config());
  map::UpdatePolicy policy(map.config().updates, map.config().tree.resolution_m);
  LocalOccupancy local;
  // The next publication after keyframe k, as the server would send it.
  const auto after_keyframe = [&](size_t k, bool send_ok) {
    EXPECT_TRUE(map.insert_keyframe(scene.keyframes[k]).ok());
    EXPECT_TRUE(map.wait_idle());
    auto update = policy.next(map);
    EXPECT_TRUE(update.has_value());
    policy.sent(send_ok);
    return update.value_or(MapUpdateRecord{});
  };
  auto snapshot = policy.next(map);
  policy.sent(true);
  ASSERT_EQ(local.apply(*snapshot).outcome, VoxelChange::kApplied);
  ASSERT_EQ(local.apply(after_keyframe(0, true)).outcome, VoxelChange::kApplied);
  (void)after_keyframe(1, true);  // this receiver misses it
  const MapUpdateRecord next = after_keyframe(2, false);
  ASSERT_EQ(next.kind, MapUpdateKind::kDelta);
  EXPECT_EQ(local.apply(next).outcome, VoxelChange::kGap);
  auto refused = local.occupied({{0.0, 0.0, 0.0}});
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("next snapshot"), std::string::npos) << refused.error();

  // After the failed send the server's next publication is a snapshot.
  const MapUpdateRecord heal = after_keyframe(3, true);
  ASSERT_EQ(heal.kind, MapUpdateKind::kSnapshot);
  ASSERT_EQ(local.apply(heal).outcome, VoxelChange::kApplied);
  size_t occupied = 0;
  EXPECT_EQ(disagreements(local, map, probe_points(map, 7), &occupied), 0u);
  EXPECT_GT(occupied, 100u);
  EXPECT_FALSE(local.occupied({{std::nan(""), 0.0, 0.0}}).ok());
}

}  // namespace
}  // namespace rgbd::planner

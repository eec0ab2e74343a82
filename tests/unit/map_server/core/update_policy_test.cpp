// UpdatePolicy: the map/updates cadence, the snapshot/delta schedule, and
// that a receiver fed with what it hands out holds exactly the map's
// occupied leaves, on plain data and on a real map.

#include "map_server/core/update_policy.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <vector>

#include "common/map_update.hpp"
#include "common/voxel_key.hpp"
#include "map_server/core/voxel_delta.hpp"
#include "map_test_scene.hpp"

namespace rgbd::map {
namespace {

using namespace std::chrono_literals;
using Clock = UpdatePolicy::Clock;

MapConfig::Updates updates(double period_s, int snapshot_every) {
  MapConfig::Updates u;
  u.period_s = period_s;
  u.snapshot_every = snapshot_every;
  return u;
}

uint64_t key(uint16_t x) {
  return pack_voxel_key({x, 100, 200, 16});
}

std::vector<uint64_t> keys(std::initializer_list<uint16_t> xs) {
  std::vector<uint64_t> out;
  for (uint16_t x : xs) out.push_back(key(x));
  return out;
}

std::vector<uint64_t> leaves_of(const OccupancyMap& map) {
  std::vector<uint64_t> out;
  map.read_tree(
      [&](const octomap::OcTree& tree, const MapVersion&) { out = occupied_leaves(tree); });
  return out;
}

TEST(UpdatePolicy, PublishesAtOnceThenOncePerPeriod) {
  UpdatePolicy p(updates(0.5, 16), 0.05);
  EXPECT_TRUE(p.enabled());
  EXPECT_EQ(p.history_depth(), 32);
  const Clock::time_point t0 = Clock::now();
  EXPECT_TRUE(p.due(t0));
  EXPECT_FALSE(p.due(t0));
  EXPECT_FALSE(p.due(t0 + 499ms));
  EXPECT_TRUE(p.due(t0 + 500ms));
  EXPECT_FALSE(p.due(t0 + 600ms));  // the period restarts at each true
  EXPECT_FALSE(p.due(t0 + 999ms));
  EXPECT_TRUE(p.due(t0 + 1200ms));
  EXPECT_FALSE(UpdatePolicy(updates(0.0, 16), 0.05).enabled());
}

TEST(UpdatePolicy, SnapshotsEveryNthDeltasBetweenAndAReceiverFollowsExactly) {
  UpdatePolicy p(updates(0.5, 3), 0.05);
  // Nothing published yet: any version, even 0 (an empty map), goes out.
  EXPECT_TRUE(p.changed(0));
  const std::vector<std::vector<uint64_t>> maps = {{},        keys({1, 2, 3}), keys({2, 3, 4, 5}),
                                                   keys({5}), keys({5, 6, 7}), keys({1, 7})};
  const std::vector<MapUpdateKind> expected = {MapUpdateKind::kSnapshot, MapUpdateKind::kDelta,
                                               MapUpdateKind::kDelta,    MapUpdateKind::kSnapshot,
                                               MapUpdateKind::kDelta,    MapUpdateKind::kDelta};
  VoxelMirror mirror;
  for (size_t i = 0; i < maps.size(); ++i) {
    const MapVersion v{10 + i, 3};
    const MapUpdateRecord r = p.next(v, maps[i]);
    p.sent(true);
    EXPECT_EQ(r.sequence, i + 1);
    EXPECT_EQ(r.kind, expected[i]) << i;
    EXPECT_EQ(r.map_version, v.map_version);
    EXPECT_EQ(r.graph_version, 3u);
    EXPECT_EQ(r.from_map_version, i == 0 ? 0u : v.map_version - 1);
    EXPECT_EQ(r.resolution, 0.05);
    EXPECT_EQ(r.occupied_total, maps[i].size());
    ASSERT_TRUE(validate(r).ok()) << validate(r).error();
    if (r.kind == MapUpdateKind::kSnapshot) {
      EXPECT_EQ(r.added, maps[i]);
      EXPECT_TRUE(r.removed.empty());
    }
    const VoxelChange change = mirror.apply(r);
    ASSERT_EQ(change.outcome, VoxelChange::kApplied) << i << ": " << change.reason;
    EXPECT_EQ(mirror.voxels(), maps[i]) << i;
    EXPECT_FALSE(p.changed(v.map_version));
    EXPECT_TRUE(p.changed(v.map_version + 1));
  }
  // Deltas hold only the change: 2,3,4,5 -> 5 removes three, adds none.
  UpdatePolicy q(updates(0.5, 16), 0.05);
  q.next({1, 0}, keys({2, 3, 4, 5}));
  const MapUpdateRecord d = q.next({2, 0}, keys({5}));
  EXPECT_EQ(d.kind, MapUpdateKind::kDelta);
  EXPECT_TRUE(d.added.empty());
  EXPECT_EQ(d.removed, keys({2, 3, 4}));
}

TEST(UpdatePolicy, AFailedSendMakesTheNextPublicationASnapshot) {
  UpdatePolicy p(updates(0.5, 4), 0.05);
  VoxelMirror mirror;
  EXPECT_EQ(mirror.apply(p.next({1, 0}, keys({1}))).outcome, VoxelChange::kApplied);
  p.sent(true);
  // Publication 2 never reaches the receiver.
  const MapUpdateRecord lost = p.next({2, 0}, keys({1, 2}));
  EXPECT_EQ(lost.kind, MapUpdateKind::kDelta);
  p.sent(false);
  const MapUpdateRecord recovery = p.next({3, 0}, keys({1, 2, 3}));
  p.sent(true);
  EXPECT_EQ(recovery.sequence, 3u);  // the sequence went on: readers see the gap
  EXPECT_EQ(recovery.kind, MapUpdateKind::kSnapshot);
  EXPECT_EQ(mirror.apply(recovery).outcome, VoxelChange::kApplied);
  EXPECT_EQ(mirror.voxels(), keys({1, 2, 3}));
  // Then back on schedule: 4 is a delta, 5 = 1 + 4 a snapshot.
  EXPECT_EQ(p.next({4, 0}, keys({3})).kind, MapUpdateKind::kDelta);
  p.sent(true);
  EXPECT_EQ(p.next({5, 0}, keys({3})).kind, MapUpdateKind::kSnapshot);
}

TEST(UpdatePolicy, OnARealMapItPublishesOnlyChangesAndTheReceiverHoldsTheTree) {
  const test::DeskScene& scene = test::desk_scene();
  OccupancyMap map(test::test_config());
  UpdatePolicy p(map.config().updates, map.config().tree.resolution_m);
  VoxelMirror mirror;

  auto empty = p.next(map);  // the first publication, of the empty map
  ASSERT_TRUE(empty.has_value());
  EXPECT_EQ(empty->kind, MapUpdateKind::kSnapshot);
  EXPECT_EQ(empty->occupied_total, 0u);
  p.sent(true);
  EXPECT_EQ(mirror.apply(*empty).outcome, VoxelChange::kApplied);
  EXPECT_FALSE(p.next(map).has_value()) << "unchanged map";

  for (size_t k = 0; k < 3; ++k) {
    ASSERT_TRUE(map.insert_keyframe(scene.keyframes[k]).ok());
    ASSERT_TRUE(map.wait_idle());
    auto r = p.next(map);
    ASSERT_TRUE(r.has_value());
    p.sent(true);
    EXPECT_EQ(r->kind, MapUpdateKind::kDelta);
    EXPECT_EQ(r->map_version, map.version().map_version);
    EXPECT_FALSE(r->added.empty());
    const VoxelChange change = mirror.apply(*r);
    ASSERT_EQ(change.outcome, VoxelChange::kApplied) << change.reason;
    EXPECT_EQ(mirror.voxels(), leaves_of(map)) << "after keyframe " << k;
    EXPECT_FALSE(p.next(map).has_value());
  }
}

}  // namespace
}  // namespace rgbd::map

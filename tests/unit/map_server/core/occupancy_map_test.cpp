#include "map_server/core/occupancy_map.hpp"

#include <random>

#include <gtest/gtest.h>

#include "map_test_scene.hpp"

namespace rgbd::map {
namespace {

using test::desk_scene;
using test::fraction;
using test::map_with;
using test::surface_points;
using test::test_config;
using test::translated;

PointsQuery points_query(std::vector<Eigen::Vector3d> points) {
  PointsQuery q;
  q.points = std::move(points);
  return q;
}

// Points a fraction t of the way from keyframe k's camera to its surfaces.
std::vector<Eigen::Vector3d> along_rays(size_t k, double t) {
  const Eigen::Vector3d c = desk_scene().keyframes[k].T_world_cam.translation();
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3d& p : surface_points(k)) {
    // Stay clear of the camera's and the surface's own voxels.
    if ((p - c).norm() * t < 0.15 || (p - c).norm() * (1 - t) < 0.15) continue;
    out.push_back(c + t * (p - c));
  }
  return out;
}

std::vector<uint8_t> full_bytes(const OccupancyMap& map) {
  auto bytes = map.map_bytes(MapFormat::kFull);
  EXPECT_TRUE(bytes.ok()) << bytes.error();
  return bytes.ok() ? bytes->bytes : std::vector<uint8_t>{};
}

TEST(OccupancyMap, SurfacesAreOccupiedRaysFreeAndHiddenSpaceUnknown) {
  auto map = map_with(4, test_config());
  const MapVersion v = map->version();
  EXPECT_EQ(v.map_version, 4u);  // one step per keyframe
  EXPECT_EQ(v.graph_version, 0u);

  for (size_t k = 0; k < 4; ++k) {
    auto surfaces = map->query_points(points_query(surface_points(k)));
    ASSERT_TRUE(surfaces.ok()) << surfaces.error();
    EXPECT_EQ(surfaces->version.map_version, 4u);
    EXPECT_GT(fraction(*surfaces, Occupancy::kOccupied), 0.9) << "keyframe " << k;
    for (double t : {0.3, 0.6}) {
      auto rays = map->query_points(points_query(along_rays(k, t)));
      ASSERT_TRUE(rays.ok()) << rays.error();
      EXPECT_GT(fraction(*rays, Occupancy::kFree), 0.95) << "keyframe " << k << " t " << t;
    }
  }
  // Under the desk top (behind it from every camera), inside the boxes on the
  // desk, above the room, far outside.
  auto hidden = map->query_points(points_query({{0.0, 1.3, 0.6},
                                                {-0.4, 1.38, 0.55},
                                                {0.4, 1.38, 0.55},
                                                {0.05, 1.25, 0.85},
                                                {-0.45, 1.05, 0.83},
                                                {0.0, 0.5, 3.5},
                                                {0.0, -40.0, 1.0},
                                                {1e6, 0.0, 0.0}}));
  ASSERT_TRUE(hidden.ok()) << hidden.error();
  for (size_t i = 0; i < hidden->points.size(); ++i) {
    EXPECT_EQ(hidden->points[i].state, Occupancy::kUnknown) << "point " << i;
    EXPECT_EQ(hidden->points[i].probability, 0.5f);
  }
  // The desk top in front of the boxes: occupied with a probability above
  // the threshold; free probabilities below it.
  auto desk = map->query_points(points_query({{-0.6, 0.85, 0.73}, {0.0, 0.45, 1.0}}));
  ASSERT_TRUE(desk.ok());
  EXPECT_EQ(desk->points[0].state, Occupancy::kOccupied);
  EXPECT_GT(desk->points[0].probability, 0.5f);
  EXPECT_EQ(desk->points[1].state, Occupancy::kFree);
  EXPECT_LT(desk->points[1].probability, 0.5f);

  // Random points in front of the cameras against the ground-truth depth.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> x(-1.8, 1.8), y(0.2, 3.0), z(0.0, 1.6);
  PointsQuery free_points, hidden_points;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3d p(x(rng), y(rng), z(rng));
    const test::Truth truth = test::ground_truth(p, 4, 0.05, map->config().sensor.max_range_m);
    if (truth == test::Truth::kFree) free_points.points.push_back(p);
    if (truth == test::Truth::kHidden) hidden_points.points.push_back(p);
  }
  ASSERT_GT(free_points.points.size(), 200u);
  ASSERT_GT(hidden_points.points.size(), 200u);
  auto seen_free = map->query_points(free_points);
  auto unseen = map->query_points(hidden_points);
  ASSERT_TRUE(seen_free.ok() && unseen.ok());
  EXPECT_GT(fraction(*seen_free, Occupancy::kFree), 0.98) << free_points.points.size();
  EXPECT_GT(fraction(*unseen, Occupancy::kUnknown), 0.98) << hidden_points.points.size();

  const MapStats s = map->stats();
  EXPECT_EQ(s.keyframes, 4u);
  EXPECT_EQ(s.keyframes_integrated, 4u);
  EXPECT_GT(s.tree_nodes, 1000u);
  EXPECT_GT(s.tree_memory_bytes, s.tree_nodes * 8);
  EXPECT_GT(s.cloud_memory_bytes, 4u * 10000 * 6);
  EXPECT_EQ(s.total_memory_bytes, 2 * s.tree_memory_bytes + s.cloud_memory_bytes);
  EXPECT_GT(s.mean_integration_ms, 0.0);
  EXPECT_EQ(s.resolution_m, 0.05);
}

TEST(OccupancyMap, GraphUpdateBeyondTheThresholdReintegratesAndTheMapFollows) {
  const auto& scene = desk_scene();
  const MapConfig config = test_config();
  // One keyframe alone: what it saw must move with it.
  auto map = map_with(1, config);
  const std::vector<Eigen::Vector3d> seen = surface_points(0);
  // Lifting leaves vertical surfaces on themselves: judge the old place by
  // the floor and the desk top only.
  std::vector<Eigen::Vector3d> horizontal;
  for (const auto& p : seen)
    if (p.z() < 0.01 || (std::abs(p.z() - 0.74) < 0.005 && std::abs(p.x()) < 0.75))
      horizontal.push_back(p);
  ASSERT_GT(horizontal.size(), 50u);
  const uint64_t before = map->version().map_version;

  const Eigen::Vector3d lift(0.0, 0.0, 0.3);
  GraphRecord graph;
  graph.version = 7;
  graph.keyframes.push_back({1, 0, translated(scene.keyframes[0].T_world_cam, lift)});
  ASSERT_TRUE(map->apply_graph(graph).ok());
  ASSERT_TRUE(map->wait_idle());
  const MapVersion after = map->version();
  EXPECT_EQ(after.map_version, before + 1);
  EXPECT_EQ(after.graph_version, 7u);
  std::vector<Eigen::Vector3d> lifted;
  for (const auto& p : seen) lifted.push_back(p + lift);
  auto moved = map->query_points(points_query(lifted));
  auto old = map->query_points(points_query(horizontal));
  ASSERT_TRUE(moved.ok() && old.ok());
  EXPECT_GT(fraction(*moved, Occupancy::kOccupied), 0.9);
  EXPECT_LT(fraction(*old, Occupancy::kOccupied), 0.1);
  EXPECT_EQ(moved->version.graph_version, 7u);

  MapStats s = map->stats();
  EXPECT_EQ(s.reintegrations_started, 1u);
  EXPECT_EQ(s.reintegrations_completed, 1u);
  EXPECT_EQ(s.last_moved_keyframes, 1u);
  EXPECT_EQ(s.keyframes_reintegrated, 1u);
  EXPECT_GT(s.last_reintegration_ms, 0.0);

  // 1 cm and 0.5 deg more: below the thresholds, nothing is re-integrated
  // but the map now reflects graph 8.
  graph.version = 8;
  Pose nudged = translated(scene.keyframes[0].T_world_cam, lift + Eigen::Vector3d(0.01, 0, 0));
  nudged.linear() = nudged.linear() * Eigen::AngleAxisd(0.5 * 3.14159265358979323846 / 180.0,
                                                        Eigen::Vector3d::UnitY())
                                          .toRotationMatrix();
  graph.keyframes[0].T_world_cam = nudged;
  ASSERT_TRUE(map->apply_graph(graph).ok());
  ASSERT_TRUE(map->wait_idle());
  EXPECT_EQ(map->version().map_version, before + 1);
  EXPECT_EQ(map->version().graph_version, 8u);
  s = map->stats();
  EXPECT_EQ(s.reintegrations_started, 1u);
  EXPECT_EQ(s.last_moved_keyframes, 0u);

  // Old or repeated graph versions are refused.
  const Status stale = map->apply_graph(graph);
  ASSERT_FALSE(stale.ok());
  EXPECT_NE(stale.error().find("stale"), std::string::npos) << stale.error();
}

// A re-integration gives exactly the tree of inserting the keyframes at the
// new poses from scratch, whatever arrived in between.
TEST(OccupancyMap, ReintegrationEqualsAMapBuiltAtTheNewPoses) {
  const auto& scene = desk_scene();
  const MapConfig config = test_config();
  auto map = map_with(3, config);
  const Pose moved2 = translated(scene.keyframes[1].T_world_cam, {0.1, -0.05, 0.0});
  const Pose moved3 = translated(scene.keyframes[2].T_world_cam, {0.0, 0.2, 0.1});
  GraphRecord g1;
  g1.version = 1;
  g1.keyframes = {{1, 0, scene.keyframes[0].T_world_cam}, {2, 0, moved2}};
  GraphRecord g2;
  g2.version = 2;
  g2.keyframes = {{1, 0, scene.keyframes[0].T_world_cam}, {2, 0, moved2}, {3, 0, moved3}};
  ASSERT_TRUE(map->apply_graph(g1).ok());
  // A keyframe and a newer graph while the first re-integration may be running.
  ASSERT_TRUE(map->insert_keyframe(scene.keyframes[3]).ok());
  ASSERT_TRUE(map->apply_graph(g2).ok());
  ASSERT_TRUE(map->wait_idle());
  EXPECT_EQ(map->version().graph_version, 2u);
  EXPECT_GE(map->stats().reintegrations_completed, 1u);

  auto reference = map_with(
      4, config, {scene.keyframes[0].T_world_cam, moved2, moved3, scene.keyframes[3].T_world_cam});
  EXPECT_TRUE(full_bytes(*map) == full_bytes(*reference));
}

TEST(OccupancyMap, AGraphPoseKnownBeforeTheKeyframeIsUsed) {
  const auto& scene = desk_scene();
  const MapConfig config = test_config();
  const Pose graph_pose = translated(scene.keyframes[0].T_world_cam, {0.0, 0.1, 0.0});
  OccupancyMap map(config);
  GraphRecord g;
  g.version = 3;
  g.keyframes = {{1, 0, graph_pose}};
  ASSERT_TRUE(map.apply_graph(g).ok());
  ASSERT_TRUE(map.wait_idle());
  EXPECT_EQ(map.version().graph_version, 3u);  // nothing to move yet
  ASSERT_TRUE(map.insert_keyframe(scene.keyframes[0]).ok());
  ASSERT_TRUE(map.wait_idle());
  auto reference = map_with(1, config, {graph_pose});
  EXPECT_TRUE(full_bytes(map) == full_bytes(*reference));
  EXPECT_EQ(map.stats().reintegrations_started, 0u);
}

// The worker's queue holds at most queue_capacity keyframes: submitting
// faster than the worker integrates makes the submitter wait (counted), and
// nothing is lost: the map equals one built with room to spare.
TEST(OccupancyMap, AFullQueueMakesTheSubmitterWaitAndLosesNothing) {
  const auto& scene = desk_scene();
  MapConfig tight = test_config();
  tight.worker.queue_capacity = 1;
  // Clouds decoded up front, so that submitting is far faster than integrating.
  std::vector<KeyframeCloud> clouds;
  for (const KeyframeRecord& k : scene.keyframes) {
    auto cloud = make_keyframe_cloud(k.frame, tight.sensor);
    ASSERT_TRUE(cloud.ok()) << cloud.error();
    clouds.push_back(std::move(*cloud));
  }
  const size_t n = 3 * clouds.size();
  const auto feed = [&](OccupancyMap& map) {
    for (size_t i = 0; i < n; ++i) {
      const size_t k = i % clouds.size();
      const Status s = map.insert_keyframe(static_cast<int64_t>(i + 1), clouds[k],
                                           scene.keyframes[k].T_world_cam);
      ASSERT_TRUE(s.ok()) << s.error();
      EXPECT_LE(map.stats().queued, map.config().worker.queue_capacity);
    }
  };
  OccupancyMap small(tight);
  feed(small);
  // A graph never waits for room, even while keyframes do.
  GraphRecord graph;
  graph.version = 1;
  ASSERT_TRUE(small.apply_graph(graph).ok());
  ASSERT_TRUE(small.wait_idle());
  const MapStats s = small.stats();
  EXPECT_EQ(s.queue_capacity, 1u);
  EXPECT_GT(s.queue_full_waits, 0u);
  EXPECT_GT(s.queue_full_wait_ms, 0.0);
  EXPECT_EQ(s.keyframes_integrated, n);
  EXPECT_EQ(s.keyframes, n);
  EXPECT_EQ(s.queued, 0u);
  EXPECT_EQ(s.version.graph_version, 1u);

  MapConfig roomy = test_config();
  roomy.worker.queue_capacity = 1000;
  OccupancyMap big(roomy);
  feed(big);
  ASSERT_TRUE(big.wait_idle());
  EXPECT_EQ(big.stats().queue_full_waits, 0u);
  EXPECT_EQ(full_bytes(small), full_bytes(big));
}

TEST(OccupancyMap, RejectsBadKeyframesAndGraphs) {
  const auto& scene = desk_scene();
  OccupancyMap map(test_config());
  ASSERT_TRUE(map.insert_keyframe(scene.keyframes[0]).ok());
  const Status again = map.insert_keyframe(scene.keyframes[0]);
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().find("already"), std::string::npos) << again.error();

  KeyframeRecord corrupt = scene.keyframes[1];
  corrupt.frame.depth.assign(10, 0xff);
  const Status bad = map.insert_keyframe(corrupt);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("keyframe 2"), std::string::npos) << bad.error();

  KeyframeCloud cloud;
  cloud.points = {{0.0f, 0.0f, 1.0f}};
  Pose nan_pose = Pose::Identity();
  nan_pose.translation().x() = std::nan("");
  EXPECT_FALSE(map.insert_keyframe(10, cloud, nan_pose).ok());
  Pose sheared = Pose::Identity();
  sheared.linear()(0, 1) = 0.5;
  EXPECT_FALSE(map.insert_keyframe(11, cloud, sheared).ok());
  Pose far = Pose::Identity();
  far.translation().x() = 5000.0;  // a 5 cm tree spans +-1638 m
  EXPECT_FALSE(map.insert_keyframe(12, cloud, far).ok());
  KeyframeCloud nan_cloud;
  nan_cloud.points = {{0.0f, std::nanf(""), 1.0f}};
  EXPECT_FALSE(map.insert_keyframe(13, nan_cloud, Pose::Identity()).ok());
  // A cloud with no points is fine (a view of nothing within range).
  EXPECT_TRUE(map.insert_keyframe(14, KeyframeCloud{}, Pose::Identity()).ok());

  GraphRecord g;
  g.version = 1;
  g.keyframes = {{1, 0, nan_pose}};
  EXPECT_FALSE(map.apply_graph(g).ok());
  g.keyframes = {{1, 0, Pose::Identity()}, {1, 0, Pose::Identity()}};
  const Status twice = map.apply_graph(g);
  ASSERT_FALSE(twice.ok());
  EXPECT_NE(twice.error().find("twice"), std::string::npos) << twice.error();
  ASSERT_TRUE(map.wait_idle());
  const MapStats s = map.stats();
  EXPECT_EQ(s.keyframes_integrated, 2u);
  EXPECT_EQ(s.keyframes_rejected, 6u);
}

}  // namespace
}  // namespace rgbd::map

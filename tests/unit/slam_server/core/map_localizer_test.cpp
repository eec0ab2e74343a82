// The map localizer on plain data: refinement against the feature map drops
// the tracks that slid off their features; relocalization without a guess.
#include "slam_server/core/map_localizer.hpp"

#include <gtest/gtest.h>

#include "stage_test_data.hpp"

namespace rgbd::slam {
namespace {

// A map of n random features (points and descriptors from the seed).
struct RandomMap {
  std::vector<Eigen::Vector3d> points;
  cv::Mat descriptors;
  FeatureMap map;
};
RandomMap random_map(int n, uint32_t seed) {
  RandomMap m;
  m.points = testing::world_points(n, seed);
  m.descriptors = testing::random_descriptors(n, seed + 1);
  for (size_t i = 0; i < m.points.size(); ++i)
    m.map.add(0, m.points[i], m.descriptors.row(int(i)), 0);
  return m;
}

TEST(MapLocalizer, RefinementFindsThePoseAndDropsTracksThatDisagree) {
  const CameraIntrinsics camera = testing::test_camera();
  const RandomMap random = random_map(200, 3);
  const auto& points = random.points;
  const FeatureMap& map = random.map;
  const Pose truth = testing::pose(0.05, -0.02, 0.1, 0.03);
  Tracks tracks;
  for (size_t i = 0; i < points.size(); ++i) {
    Track t;
    t.feature = static_cast<FeatureId>(i);
    t.has_depth = true;
    t.p_cam = truth.inverse() * points[i];
    t.information = Eigen::Matrix3d::Identity() * 1e4;       // 1 cm
    if (i % 10 == 0) t.p_cam += Eigen::Vector3d(0.2, 0, 0);  // slid off its feature
    tracks.push_back(t);
  }
  StageTimings timings;
  MapLocalizer localizer(MapLocalizer::Config{}, camera, timings);
  Localization at;
  at.T_world_cam = testing::pose(0.06, -0.01, 0.09, 0.04);  // the VO guess, a little off
  localizer.refine(map, tracks, at);
  EXPECT_EQ(at.map_matches, 180);
  EXPECT_EQ(tracks.size(), 180u);
  for (const Track& t : tracks) EXPECT_NE(t.feature % 10, 0u);
  EXPECT_LT((at.T_world_cam.translation() - truth.translation()).norm(), 1e-6);
  EXPECT_TRUE(at.failure.empty());

  // Too few map features: a failure, no matches, the pose untouched.
  tracks.resize(5);
  Localization few;
  few.T_world_cam = truth;
  localizer.refine(map, tracks, few);
  EXPECT_EQ(few.map_matches, 0);
  EXPECT_EQ(few.failure.rfind("map:", 0), 0u) << few.failure;
}

TEST(MapLocalizer, RelocalizesALostCameraByDescriptorsWithoutAGuess) {
  const CameraIntrinsics camera = testing::test_camera();
  const RandomMap random = random_map(300, 5);
  const auto& points = random.points;
  const cv::Mat& descriptors = random.descriptors;
  const FeatureMap& map = random.map;
  const Pose truth = testing::pose(0.2, 0.0, -0.1, 0.1);
  FrameKeypointSet keypoints = testing::observe(points, descriptors, truth, camera);
  ASSERT_GT(keypoints.keypoints.size(), 150u);
  DepthConfig depth_config;
  DepthNoiseConfig noise;
  const DepthSampler depth(camera, depth_config, noise);
  StageTimings timings;
  MapLocalizer localizer(MapLocalizer::Config{}, camera, timings);
  Tracks tracks;
  Localization at;
  at.T_world_cam = testing::pose(-1.0, 0.5, 0.0, 1.0);  // the last pose: far off
  std::mt19937 rng(1);
  ASSERT_TRUE(localizer.recover(map, keypoints, depth, 9, tracks, at, rng));
  EXPECT_TRUE(at.relocalized);
  EXPECT_GT(at.map_matches, 100);
  EXPECT_LT((at.T_world_cam.translation() - truth.translation()).norm(), 1e-3);

  // Relocalization off: the far-off pose finds nothing.
  MapLocalizer::Config off;
  off.relocalization.enabled = false;
  MapLocalizer without(off, camera, timings);
  Tracks none;
  Localization lost;
  lost.T_world_cam = testing::pose(-1.0, 0.5, 0.0, 1.0);
  FrameKeypointSet again = testing::observe(points, descriptors, truth, camera);
  EXPECT_FALSE(without.recover(map, again, depth, 9, none, lost, rng));
  EXPECT_FALSE(lost.relocalized);
}

TEST(MapLocalizer, ReanchorsAFrameThatFewFeaturesHoldAtAWrongPose) {
  const CameraIntrinsics camera = testing::test_camera();
  const RandomMap random = random_map(300, 7);
  const auto& points = random.points;
  const cv::Mat& descriptors = random.descriptors;
  const FeatureMap& map = random.map;
  const Pose truth = testing::pose(0.1, 0.05, -0.05, 0.05);
  const Pose inherited = testing::pose(0.25, 0.0, -0.05, 0.2);  // ~9 degrees and 15 cm off
  DepthConfig depth_config;
  DepthNoiseConfig noise;
  const DepthSampler depth(camera, depth_config, noise);
  // The tracks a wrong pose kept: 15 features that happen to agree with it.
  Tracks tracks;
  for (size_t i = 0; i < 15; ++i) {
    Track t;
    t.feature = static_cast<FeatureId>(i);
    t.has_depth = true;
    t.p_cam = inherited.inverse() * points[i];
    t.information = Eigen::Matrix3d::Identity() * 1e4;
    tracks.push_back(t);
  }
  StageTimings timings;
  MapLocalizer localizer(MapLocalizer::Config{}, camera, timings);
  std::mt19937 rng(3);
  Localization at;
  at.T_world_cam = inherited;
  at.map_matches = 15;
  FrameKeypointSet keypoints = testing::observe(points, descriptors, truth, camera);
  ASSERT_TRUE(localizer.reanchor(map, keypoints, depth, 4, tracks, at, rng));
  EXPECT_TRUE(at.relocalized);
  EXPECT_GT(at.map_matches, 100);
  EXPECT_LT((at.T_world_cam.translation() - truth.translation()).norm(), 1e-3);

  // A pose the map already holds well is kept.
  Tracks held;
  Localization good;
  good.T_world_cam = truth;
  localizer.refine(map, held, good);
  FrameKeypointSet again = testing::observe(points, descriptors, truth, camera);
  localizer.match_untracked(map, again, depth, held, good, rng);
  const int matches = good.map_matches;
  ASSERT_GT(matches, 100);
  FrameKeypointSet third = testing::observe(points, descriptors, truth, camera);
  EXPECT_FALSE(localizer.reanchor(map, third, depth, 5, held, good, rng));
  EXPECT_EQ(good.map_matches, matches);
  EXPECT_FALSE(good.relocalized);
}

TEST(MapLocalizer, ABlurredFrameNeedsAShareOfItsCandidatesAsInliers) {
  const CameraIntrinsics camera = testing::test_camera();
  const RandomMap random = random_map(100, 9);
  const auto& points = random.points;
  const FeatureMap& map = random.map;
  const Pose truth = testing::pose(0.0, 0.0, 0.0, 0.0);
  auto tracks_with_outliers = [&] {
    std::mt19937 noise(11);
    std::normal_distribution<double> offset(0.0, 0.2);
    Tracks tracks;
    for (size_t i = 0; i < points.size(); ++i) {
      Track t;
      t.feature = static_cast<FeatureId>(i);
      t.has_depth = true;
      t.p_cam = truth.inverse() * points[i];
      // Four of five tracks slid, each its own way.
      if (i % 5 != 0) t.p_cam += Eigen::Vector3d(offset(noise), offset(noise), offset(noise));
      t.information = Eigen::Matrix3d::Identity() * 1e4;
      tracks.push_back(t);
    }
    return tracks;
  };
  MapLocalizer::Config config;
  config.refinement.blurred_min_inlier_share = 0.3;
  StageTimings timings;
  MapLocalizer localizer(config, camera, timings);
  Tracks sharp_tracks = tracks_with_outliers();
  Localization sharp;
  sharp.T_world_cam = truth;
  localizer.refine(map, sharp_tracks, sharp, nullptr, false);
  EXPECT_EQ(sharp.map_matches, 20);
  Tracks blurred_tracks = tracks_with_outliers();
  Localization blurred;
  blurred.T_world_cam = truth;
  localizer.refine(map, blurred_tracks, blurred, nullptr, true);
  EXPECT_EQ(blurred.map_matches, 0);
  EXPECT_NE(blurred.failure.find("20 inliers of 100 candidates"), std::string::npos)
      << blurred.failure;
  EXPECT_EQ(blurred_tracks.size(), 100u);  // nothing dropped on a failed refinement
}

}  // namespace
}  // namespace rgbd::slam

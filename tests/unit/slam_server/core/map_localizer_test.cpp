// The map localizer on plain data: refinement against the feature map drops
// the tracks that slid off their features; relocalization without a guess.
#include "slam_server/core/map_localizer.hpp"

#include <gtest/gtest.h>

#include "stage_test_data.hpp"

namespace rgbd::slam {
namespace {

TEST(MapLocalizer, RefinementFindsThePoseAndDropsTracksThatDisagree) {
  const CameraIntrinsics camera = testing::test_camera();
  const auto points = testing::world_points(200, 3);
  const cv::Mat descriptors = testing::random_descriptors(200, 4);
  FeatureMap map;
  for (size_t i = 0; i < points.size(); ++i) map.add(0, points[i], descriptors.row(int(i)), 0);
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
  const auto points = testing::world_points(300, 5);
  const cv::Mat descriptors = testing::random_descriptors(300, 6);
  FeatureMap map;
  for (size_t i = 0; i < points.size(); ++i) map.add(0, points[i], descriptors.row(int(i)), 0);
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

}  // namespace
}  // namespace rgbd::slam

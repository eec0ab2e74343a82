// The keyframe builder on plain data: measurements of tracked features, new
// features from free keypoints, the VO edge of a weakly tied keyframe.
#include "slam_server/core/keyframe_builder.hpp"

#include <gtest/gtest.h>

#include "stage_test_data.hpp"

namespace rgbd::slam {
namespace {

struct Scene {
  CameraIntrinsics camera = testing::test_camera();
  std::vector<Eigen::Vector3d> points = testing::world_points(300, 1);
  cv::Mat descriptors = testing::random_descriptors(300, 2);
  DepthConfig depth_config;
  DepthNoiseConfig noise;
  DepthSampler depth{camera, depth_config, noise};
};

TEST(KeyframeBuilder, TheFirstKeyframeHoldsTheGaugeAndAnchorsNewFeatures) {
  Scene s;
  KeyframeBuilder builder(KeyframeBuilderConfig{}, 400);
  const FrameKeypointSet keypoints =
      testing::observe(s.points, s.descriptors, Pose::Identity(), s.camera);
  Tracks tracks;
  TrackingMap map;
  const BuiltKeyframe kf =
      builder.build(7, Pose::Identity(), std::nullopt, keypoints, s.depth, tracks, map);
  EXPECT_EQ(kf.update.keyframe.id, 0u);
  EXPECT_TRUE(kf.update.keyframe.fixed);
  EXPECT_EQ(kf.update.keyframe.stamp_ns, 7);
  EXPECT_EQ(kf.reobserved, 0);
  EXPECT_EQ(kf.new_features, static_cast<int>(kf.update.new_features.size()));
  EXPECT_GT(kf.new_features, 250);
  // Every new feature is measured once by its keyframe, tracked, and in the map.
  EXPECT_EQ(kf.update.measurements.size(), kf.update.new_features.size());
  EXPECT_EQ(tracks.size(), kf.update.new_features.size());
  EXPECT_EQ(map.features.size(), kf.update.new_features.size());
  EXPECT_EQ(map.keyframe_features.at(0), kf.features);
  EXPECT_TRUE(kf.update.pose_constraints.empty());
  for (const GraphFeature& f : kf.update.new_features) {
    const MapFeature* m = map.features.find(f.id);
    ASSERT_NE(m, nullptr);
    EXPECT_LT((m->p_world - f.p_anchor).norm(), 1e-12);  // identity pose
  }
}

TEST(KeyframeBuilder, ReobservedFeaturesBecomeMeasurementsAndFewOfThemAddAVoEdge) {
  Scene s;
  KeyframeBuilder builder(KeyframeBuilderConfig{}, 400);
  Tracks tracks;
  TrackingMap map;
  const BuiltKeyframe first = builder.build(
      0, Pose::Identity(), std::nullopt,
      testing::observe(s.points, s.descriptors, Pose::Identity(), s.camera), s.depth, tracks, map);
  // The next keyframe still tracks 50 of the features (fewer than the 80 of
  // pose_edge_below_measurements): measurements and a VO edge.
  tracks.resize(50);
  const Pose T_world_kf = testing::pose(0.1, 0, 0, 0.05);
  FrameKeypointSet keypoints = testing::observe(s.points, s.descriptors, T_world_kf, s.camera);
  for (size_t i = 0; i < 50 && i < keypoints.free.size(); ++i) keypoints.free[i] = false;
  const BuiltKeyframe second = builder.build(1, T_world_kf, KeyframeBuilder::Previous{0, 120},
                                             keypoints, s.depth, tracks, map);
  EXPECT_EQ(second.update.keyframe.id, 1u);
  EXPECT_FALSE(second.update.keyframe.fixed);
  EXPECT_EQ(second.reobserved, 50);
  ASSERT_EQ(second.update.pose_constraints.size(), 1u);
  const PoseConstraint& edge = second.update.pose_constraints[0];
  EXPECT_EQ(edge.from, 0u);
  EXPECT_EQ(edge.to, 1u);
  EXPECT_TRUE(edge.T_from_to.isApprox(T_world_kf, 1e-12));
  // New features top the tracks up to 400 and are anchored at keyframe 1.
  EXPECT_EQ(static_cast<int>(tracks.size()), 50 + second.new_features);
  EXPECT_LE(tracks.size(), 400u);
  for (const GraphFeature& f : second.update.new_features) EXPECT_EQ(f.anchor, 1u);
  EXPECT_EQ(map.keyframe_features.at(1).size(), 50u + second.update.new_features.size());
  EXPECT_EQ(first.features.size(), map.keyframe_features.at(0).size());
}

}  // namespace
}  // namespace rgbd::slam

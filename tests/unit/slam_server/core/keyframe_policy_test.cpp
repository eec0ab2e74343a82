// The keyframe policy on plain inputs: when a keyframe is needed, its
// deferral on blurred frames, and revisits.
#include "slam_server/core/keyframe_policy.hpp"

#include <gtest/gtest.h>

#include "stage_test_data.hpp"

namespace rgbd::slam {
namespace {

KeyframePolicy::Config config() {
  KeyframePolicy::Config c;
  c.blur_gating.max_deferred_frames = 3;
  return c;
}

TEST(KeyframePolicy, NeedsAKeyframeOnLowCovisibilityMotionFewTracksOrTime) {
  KeyframePolicy policy(config());
  const Pose still = Pose::Identity();
  EXPECT_FALSE(policy.decide(TrackingStatus::kTracking, false, still, 0.95, 300).needed);
  EXPECT_TRUE(policy.decide(TrackingStatus::kTracking, false, still, 0.5, 300).needed);
  EXPECT_TRUE(
      policy.decide(TrackingStatus::kTracking, false, testing::pose(0.11, 0, 0, 0), 0.95, 300)
          .needed);
  EXPECT_TRUE(
      policy.decide(TrackingStatus::kTracking, false, testing::pose(0, 0, 0, 0.15), 0.95,
                    300)
          .needed);  // 8.6 deg
  EXPECT_TRUE(policy.decide(TrackingStatus::kTracking, false, still, 0.95, 100).needed);
  // A lost frame never makes one.
  EXPECT_FALSE(policy.decide(TrackingStatus::kLost, false, still, 0.0, 0).needed);
}

TEST(KeyframePolicy, MaxFramesBetweenCountsFromTheLastKeyframe) {
  KeyframePolicy policy(config());
  int needed_at = 0;
  for (int i = 1; i <= 20 && !needed_at; ++i)
    if (policy.decide(TrackingStatus::kTracking, false, Pose::Identity(), 1.0, 300).needed)
      needed_at = i;
  EXPECT_EQ(needed_at, KeyframeConfig{}.max_frames_between);
  policy.keyframe_taken();
  EXPECT_FALSE(policy.decide(TrackingStatus::kTracking, false, Pose::Identity(), 1.0, 300).needed);
}

TEST(KeyframePolicy, ABlurredFrameDefersTheKeyframeAtMostMaxDeferredFrames) {
  KeyframePolicy policy(config());
  int deferred = 0;
  for (int i = 0; i < 5; ++i) {
    const KeyframeDecision d =
        policy.decide(TrackingStatus::kTracking, true, Pose::Identity(), 0.1, 300);
    EXPECT_TRUE(d.needed);
    deferred += d.deferred ? 1 : 0;
    if (!d.deferred) break;
  }
  EXPECT_EQ(deferred, 3);
  // A sharp frame takes the keyframe at once.
  EXPECT_FALSE(
      policy.decide(TrackingStatus::kTracking, false, Pose::Identity(), 0.1, 300).deferred);
}

TEST(KeyframePolicy, JudgesSharpnessAgainstTheSharpestRecentFrame) {
  KeyframePolicy policy(config());
  RgbdFrame frame;
  frame.sharpness = 100.0f;
  EXPECT_FALSE(policy.judge_sharpness(frame, cv::Mat()).blurred);
  frame.sharpness = 40.0f;  // below half of 100
  const auto s = policy.judge_sharpness(frame, cv::Mat());
  EXPECT_TRUE(s.blurred);
  EXPECT_FLOAT_EQ(s.score, 40.0f);
  frame.sharpness = 60.0f;
  EXPECT_FALSE(policy.judge_sharpness(frame, cv::Mat()).blurred);
}

TEST(KeyframePolicy, RevisitsTheNearestKeyframeThatStillSeesItsFeatures) {
  KeyframePolicy policy(config());
  TrackingMap map;
  map.T_world_kf[0] = Pose::Identity();
  map.T_world_kf[1] = testing::pose(0.03, 0, 0, 0);
  map.T_world_kf[2] = testing::pose(1.0, 0, 0, 0);  // far away
  for (KeyframeId k = 0; k < 3; ++k)
    for (FeatureId f = 0; f < 10; ++f) map.keyframe_features[k].push_back(k * 100 + f);
  Tracks tracks(200);
  // The camera tracks 8 of keyframe 1's 10 features and 2 of keyframe 0's.
  for (FeatureId f = 0; f < 8; ++f) tracks[f].feature = 100 + f;
  for (FeatureId f = 0; f < 2; ++f) tracks[8 + f].feature = f;
  const auto revisited = policy.revisited(map, testing::pose(0.02, 0, 0, 0), tracks);
  ASSERT_TRUE(revisited.has_value());
  EXPECT_EQ(*revisited, 1u);
  // Too few of its features seen: no revisit (a new keyframe is made).
  for (FeatureId f = 0; f < 8; ++f) tracks[f].feature = kNoFeature;
  EXPECT_FALSE(policy.revisited(map, testing::pose(0.02, 0, 0, 0), tracks).has_value());
  // Nothing near.
  EXPECT_FALSE(policy.revisited(map, testing::pose(0.5, 0, 0, 0), tracks).has_value());
}

}  // namespace
}  // namespace rgbd::slam

#include "slam_server/core/slam_config.hpp"

#include <gtest/gtest.h>

namespace rgbd::slam {
namespace {

TEST(SlamConfig, ShippedConfigLoadsAndEqualsTheDefaults) {
  auto shipped = SlamConfig::load(std::string(RGBD_SOURCE_DIR) + "/deploy/config/slam_server.yaml");
  ASSERT_TRUE(shipped.ok()) << shipped.error();
  auto defaults = SlamConfig::load("");
  ASSERT_TRUE(defaults.ok());
  // The shipped file documents the defaults; it must not drift from them.
  EXPECT_EQ(shipped->to_yaml(), defaults->to_yaml());
}

TEST(SlamConfig, RejectsUnknownKeysAndBadRanges) {
  auto unknown = SlamConfig::from_yaml(YAML::Load("tracker: {orb_featurs: 500}"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("tracker.orb_featurs: unknown key"), std::string::npos)
      << unknown.error();

  auto bad = SlamConfig::from_yaml(
      YAML::Load("ransac: {inlier_distance_m: -1}\ntracker: {lk_window_px: 4}"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("ransac.inlier_distance_m"), std::string::npos) << bad.error();
  EXPECT_NE(bad.error().find("tracker.lk_window_px"), std::string::npos) << bad.error();

  auto wrong_type = SlamConfig::from_yaml(YAML::Load("keyframe_builder: {max_new_features: many}"));
  EXPECT_FALSE(wrong_type.ok());

  EXPECT_FALSE(SlamConfig::load("/nonexistent/slam.yaml").ok());
}

TEST(SlamConfig, ReadsOverrides) {
  auto config = SlamConfig::from_yaml(YAML::Load("tracker: {orb_features: 700}\nseed: 9"));
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->frontend.tracker.orb_features, 700);
  EXPECT_EQ(config->frontend.seed, 9u);

  // The walking robot's sections: the blur gate, the loop closure and its
  // verification (flat keys, like relocalization's).
  auto walking = SlamConfig::from_yaml(
      YAML::Load("blur_gating: {enabled: false, min_relative_sharpness: 0.4}\n"
                 "loop_closure: {vocabulary_words: 800, min_inliers: 60}\n"
                 "relocalization: {min_inliers: 25}"));
  ASSERT_TRUE(walking.ok()) << walking.error();
  EXPECT_FALSE(walking->frontend.blur_gating.enabled);
  EXPECT_DOUBLE_EQ(walking->frontend.blur_gating.min_relative_sharpness, 0.4);
  EXPECT_EQ(walking->frontend.loop_closure.vocabulary_words, 800);
  EXPECT_EQ(walking->frontend.loop_closure.verification.min_inliers, 60);
  EXPECT_EQ(walking->frontend.relocalization.search.min_inliers, 25);

  auto bad = SlamConfig::from_yaml(
      YAML::Load("blur_gating: {min_relative_sharpness: 1.5}\nloop_closure: {candidates: 0}"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("blur_gating.min_relative_sharpness"), std::string::npos)
      << bad.error();
  EXPECT_NE(bad.error().find("loop_closure.candidates"), std::string::npos) << bad.error();
}

}  // namespace
}  // namespace rgbd::slam

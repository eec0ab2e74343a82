#include <gtest/gtest.h>

#include "clients/viewer/viewer_config.hpp"

namespace rgbd::viewer {
namespace {

TEST(ViewerConfig, ShippedConfigLoadsAndEqualsTheDefaults) {
  auto shipped =
      ViewerConfig::load(std::string(RGBD_SOURCE_DIR) + "/deploy/config/slam_viewer.yaml");
  ASSERT_TRUE(shipped.ok()) << shipped.error();
  auto defaults = ViewerConfig::load("");
  ASSERT_TRUE(defaults.ok()) << defaults.error();
  EXPECT_EQ(shipped->to_yaml(), defaults->to_yaml());
}

TEST(ViewerConfig, RoundTripsThroughYaml) {
  ViewerConfig c;
  c.name = "lab";
  c.http.port = 9000;
  c.cloud.pixel_step = 4;
  c.browsers.max_queue_mb = 64;
  auto back = ViewerConfig::from_yaml(YAML::Load(c.to_yaml()));
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->to_yaml(), c.to_yaml());
}

TEST(ViewerConfig, RefusesUnknownKeysAndBadValuesListingEach) {
  auto unknown = ViewerConfig::from_yaml(YAML::Load("http: {prot: 80}"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("http.prot"), std::string::npos) << unknown.error();
  auto bad = ViewerConfig::from_yaml(
      YAML::Load("http: {port: 70000}\ncloud: {pixel_step: 0, max_range_m: -1}\n"
                 "browsers: {counters_period_s: 0}"));
  ASSERT_FALSE(bad.ok());
  for (const char* key :
       {"http.port", "cloud.pixel_step", "cloud.max_range_m", "browsers.counters_period_s"})
    EXPECT_NE(bad.error().find(key), std::string::npos) << key << " in: " << bad.error();
  EXPECT_FALSE(ViewerConfig::from_yaml(YAML::Load("http: {port: eighty}")).ok());
  EXPECT_FALSE(ViewerConfig::load("/nonexistent/viewer.yaml").ok());
}

}  // namespace
}  // namespace rgbd::viewer

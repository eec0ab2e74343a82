#include "map_server/core/map_config.hpp"

#include <gtest/gtest.h>

namespace rgbd::map {
namespace {

TEST(MapConfig, ShippedConfigLoadsAndEqualsTheDefaults) {
  auto shipped = MapConfig::load(std::string(RGBD_SOURCE_DIR) + "/deploy/config/map_server.yaml");
  ASSERT_TRUE(shipped.ok()) << shipped.error();
  auto defaults = MapConfig::load("");
  ASSERT_TRUE(defaults.ok()) << defaults.error();
  // The shipped file documents the defaults; it must not drift from them.
  EXPECT_EQ(shipped->to_yaml(), defaults->to_yaml());
  EXPECT_EQ(defaults->frame_id, "map");
  EXPECT_EQ(defaults->tree.resolution_m, 0.05);
  EXPECT_EQ(defaults->sensor.max_range_m, 4.0);
  EXPECT_EQ(defaults->sensor_model.prob_hit, 0.7);
  EXPECT_EQ(defaults->sensor_model.prob_miss, 0.4);
  EXPECT_EQ(defaults->sensor_model.clamping_min, 0.12);
  EXPECT_EQ(defaults->sensor_model.clamping_max, 0.97);
  EXPECT_TRUE(defaults->tree.discretize);
  EXPECT_EQ(defaults->updates.period_s, 0.5);
  EXPECT_EQ(defaults->updates.snapshot_every, 16);
}

TEST(MapConfig, RejectsUnknownKeysAndBadRanges) {
  auto unknown = MapConfig::from_yaml(YAML::Load("tree: {resolution: 0.05}"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("tree.resolution: unknown key"), std::string::npos)
      << unknown.error();
  auto top = MapConfig::from_yaml(YAML::Load("octree: {}"));
  ASSERT_FALSE(top.ok());
  EXPECT_NE(top.error().find("octree: unknown key"), std::string::npos) << top.error();

  auto bad = MapConfig::from_yaml(
      YAML::Load("tree: {resolution_m: 0.005}\nsensor: {pixel_step: 0, max_range_m: 0.05}\n"
                 "sensor_model: {prob_hit: 0.4, clamping_max: 1.0}\n"
                 "limits: {max_points: 0}\nautosave: {period_s: 10}"));
  ASSERT_FALSE(bad.ok());
  for (const char* key :
       {"tree.resolution_m", "sensor.pixel_step", "sensor.max_range_m", "sensor_model.prob_hit",
        "sensor_model.clamping_max", "limits.max_points", "autosave.path"})
    EXPECT_NE(bad.error().find(key), std::string::npos) << key << " in " << bad.error();

  auto no_frame = MapConfig::from_yaml(YAML::Load("frame_id: ''"));
  ASSERT_FALSE(no_frame.ok());
  EXPECT_NE(no_frame.error().find("frame_id: must be a non-empty name"), std::string::npos)
      << no_frame.error();
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("frame_id: [map]")).ok());
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("tree: {resolution_m: fine}")).ok());
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("limits: {max_points: -5}")).ok());
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("autosave: {path: map.png}")).ok());
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("tree: [1, 2]")).ok());
  EXPECT_FALSE(MapConfig::load("/nonexistent/map_server.yaml").ok());
}

TEST(MapConfig, WorkerQueueCapacityIsBounded) {
  auto defaults = MapConfig::load("");
  ASSERT_TRUE(defaults.ok());
  EXPECT_EQ(defaults->worker.queue_capacity, 64u);
  auto one = MapConfig::from_yaml(YAML::Load("worker: {queue_capacity: 1}"));
  ASSERT_TRUE(one.ok()) << one.error();
  EXPECT_EQ(one->worker.queue_capacity, 1u);
  for (const char* bad : {"worker: {queue_capacity: 0}", "worker: {queue_capacity: 100001}",
                          "worker: {capacity: 8}"}) {
    auto r = MapConfig::from_yaml(YAML::Load(bad));
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.error().find("worker."), std::string::npos) << r.error();
  }
}

TEST(MapConfig, UpdatesSectionIsValidated) {
  auto off = MapConfig::from_yaml(YAML::Load("updates: {period_s: 0, snapshot_every: 1}"));
  ASSERT_TRUE(off.ok()) << off.error();
  EXPECT_EQ(off->updates.period_s, 0.0);
  EXPECT_EQ(off->updates.snapshot_every, 1);

  auto bad = MapConfig::from_yaml(YAML::Load("updates: {period_s: -1, snapshot_every: 0}"));
  ASSERT_FALSE(bad.ok());
  for (const char* key : {"updates.period_s", "updates.snapshot_every"})
    EXPECT_NE(bad.error().find(key), std::string::npos) << key << " in " << bad.error();
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("updates: {period_s: .nan}")).ok());
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("updates: {period_s: .inf}")).ok());
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("updates: {snapshot_every: 100000}")).ok());
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("updates: {snapshot_every: 2.5}")).ok());
  EXPECT_FALSE(MapConfig::from_yaml(YAML::Load("updates: {snapshot_every: -3}")).ok());
  auto unknown = MapConfig::from_yaml(YAML::Load("updates: {period: 1}"));
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("updates.period: unknown key"), std::string::npos)
      << unknown.error();
}

TEST(MapConfig, ReadsOverrides) {
  auto config = MapConfig::from_yaml(
      YAML::Load("frame_id: odom_gravity\n"
                 "tree: {resolution_m: 0.01, discretize: false}\n"
                 "sensor: {pixel_step: 4}\nreintegration: {translation_m: 0.05}\n"
                 "autosave: {path: /tmp/m.bt, period_s: 30}\n"
                 "updates: {period_s: 2, snapshot_every: 4}"));
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->frame_id, "odom_gravity");
  EXPECT_EQ(config->tree.resolution_m, 0.01);
  EXPECT_FALSE(config->tree.discretize);
  EXPECT_EQ(config->sensor.pixel_step, 4);
  EXPECT_EQ(config->reintegration.translation_m, 0.05);
  EXPECT_EQ(config->reintegration.rotation_deg, 1.0);  // untouched keys keep their defaults
  EXPECT_EQ(config->autosave.path, "/tmp/m.bt");
  EXPECT_EQ(config->updates.period_s, 2.0);
  EXPECT_EQ(config->updates.snapshot_every, 4);
  // What to_yaml writes reads back as the same configuration.
  auto again = MapConfig::from_yaml(YAML::Load(config->to_yaml()));
  ASSERT_TRUE(again.ok()) << again.error();
  EXPECT_EQ(again->to_yaml(), config->to_yaml());
}

}  // namespace
}  // namespace rgbd::map

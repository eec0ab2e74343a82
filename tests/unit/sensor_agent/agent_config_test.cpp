// AgentConfig: the shipped file is the defaults; bad files fail clearly.
#include "sensor_agent/agent_config.hpp"

#include <gtest/gtest.h>

namespace rgbd::agent {
namespace {

bool mentions(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(AgentConfig, ShippedConfigLoadsAndEqualsTheDefaults) {
  auto shipped =
      AgentConfig::load(std::string(RGBD_SOURCE_DIR) + "/deploy/config/sensor_agent.yaml");
  ASSERT_TRUE(shipped.ok()) << shipped.error();
  auto defaults = AgentConfig::load("");
  ASSERT_TRUE(defaults.ok()) << defaults.error();
  // The shipped file documents the defaults; it must not drift from them.
  EXPECT_EQ(shipped->to_yaml(), defaults->to_yaml());
  EXPECT_EQ(defaults->to_yaml(), AgentConfig{}.to_yaml());
  EXPECT_TRUE(AgentConfig{}.validate().ok());
}

TEST(AgentConfig, ToYamlRoundTrips) {
  AgentConfig c;
  c.source = "tum:/data/fr1";
  c.depth_codec = "rvl";
  c.pace = "reliable";
  c.dds.domain = 7;
  c.synthetic.noise = 0.01;
  auto back = AgentConfig::from_yaml(YAML::Load(c.to_yaml()));
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->to_yaml(), c.to_yaml());
}

TEST(AgentConfig, RejectsUnknownKeysWithTheirPath) {
  auto top = AgentConfig::from_yaml(YAML::Load("sourse: openni2"));
  ASSERT_FALSE(top.ok());
  EXPECT_TRUE(mentions(top.error(), "sourse: unknown key")) << top.error();
  auto nested = AgentConfig::from_yaml(YAML::Load("dds: {domian: 3}"));
  ASSERT_FALSE(nested.ok());
  EXPECT_TRUE(mentions(nested.error(), "dds.domian: unknown key")) << nested.error();
}

TEST(AgentConfig, RejectsBadValuesListingEveryOne) {
  auto bad = AgentConfig::from_yaml(
      YAML::Load("depth_codec: jpeg\njpeg_quality: 0\npace: slow\nack_window: 0\n"
                 "synthetic: {frames: 0}\nsource: webcam"));
  ASSERT_FALSE(bad.ok());
  for (const char* key :
       {"depth_codec", "jpeg_quality", "pace", "ack_window", "synthetic.frames", "source"})
    EXPECT_TRUE(mentions(bad.error(), key)) << key << " missing in: " << bad.error();
  EXPECT_TRUE(mentions(bad.error(), "png16")) << "the valid codecs are named: " << bad.error();

  auto wrong_type = AgentConfig::from_yaml(YAML::Load("max_frames: many"));
  ASSERT_FALSE(wrong_type.ok());
  EXPECT_TRUE(mentions(wrong_type.error(), "max_frames")) << wrong_type.error();

  auto negative = AgentConfig::from_yaml(YAML::Load("dds: {domain: -1}"));
  EXPECT_FALSE(negative.ok());
  auto too_big = AgentConfig::from_yaml(YAML::Load("dds: {domain: 300}"));
  EXPECT_FALSE(too_big.ok());

  auto camera = AgentConfig::from_yaml(YAML::Load("camera: /nonexistent/camera.yaml"));
  ASSERT_FALSE(camera.ok());
  EXPECT_TRUE(mentions(camera.error(), "camera")) << camera.error();

  auto live_reliable = AgentConfig::from_yaml(YAML::Load("pace: reliable\nqos: live"));
  ASSERT_FALSE(live_reliable.ok());
  EXPECT_TRUE(mentions(live_reliable.error(), "qos")) << live_reliable.error();

  auto device_loop = AgentConfig::from_yaml(YAML::Load("source: openni2\nloop: true"));
  EXPECT_FALSE(device_loop.ok());

  EXPECT_FALSE(AgentConfig::load("/nonexistent/sensor_agent.yaml").ok());
}

TEST(AgentConfig, ParsesEverySourceForm) {
  auto device = SourceSpec::parse("openni2");
  ASSERT_TRUE(device.ok());
  EXPECT_EQ(device->kind, SourceSpec::Kind::kOpenNI2Device);
  EXPECT_TRUE(device->is_live());
  const std::pair<const char*, SourceSpec::Kind> forms[] = {
      {"oni:/a/b.oni", SourceSpec::Kind::kOniFile},
      {"tum:/data/fr1", SourceSpec::Kind::kTumFolder},
      {"recording:/tmp/r.rec", SourceSpec::Kind::kRecording},
      {"synthetic:rotation", SourceSpec::Kind::kSynthetic},
  };
  for (const auto& [text, kind] : forms) {
    auto spec = SourceSpec::parse(text);
    ASSERT_TRUE(spec.ok()) << text << ": " << spec.error();
    EXPECT_EQ(spec->kind, kind);
    EXPECT_FALSE(spec->is_live());
    EXPECT_EQ(spec->to_string(), text);
  }
  EXPECT_FALSE(SourceSpec::parse("tum:").ok());
  EXPECT_FALSE(SourceSpec::parse("synthetic:garden").ok());
  auto unknown = SourceSpec::parse("kinect");
  ASSERT_FALSE(unknown.ok());
  EXPECT_TRUE(mentions(unknown.error(), "oni:FILE")) << unknown.error();
}

TEST(AgentConfig, AutoQosIsLiveOnlyForADeviceWithoutReliablePace) {
  AgentConfig c;
  c.source = "openni2";
  EXPECT_EQ(c.effective_qos(), QosChoice::kLive);
  c.pace = "reliable";
  EXPECT_EQ(c.effective_qos(), QosChoice::kReplay);
  c.pace = "recorded";
  c.source = "oni:/x.oni";
  EXPECT_EQ(c.effective_qos(), QosChoice::kReplay);
  c.source = "tum:/x";
  EXPECT_EQ(c.effective_qos(), QosChoice::kReplay);
  c.qos = "live";
  EXPECT_EQ(c.effective_qos(), QosChoice::kLive);
}

TEST(AgentConfig, DefaultDdsXmlIsTheCheckoutsOneHostProfile) {
  AgentConfig c;
  EXPECT_EQ(c.dds_xml_path(), std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml");
  c.dds.xml = "/etc/lan.xml";
  EXPECT_EQ(c.dds_xml_path(), "/etc/lan.xml");
}

}  // namespace
}  // namespace rgbd::agent

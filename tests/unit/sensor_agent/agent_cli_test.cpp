// The sensor_agent executable's command line: help, bad arguments and
// configurations (exit 2), sources that cannot be opened (exit 3). None of
// these runs reaches DDS.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "tests/process_util.hpp"

#include "sensor_agent/agent_config.hpp"

namespace fs = std::filesystem;

namespace {

using rgbd::test::CommandResult;

CommandResult run_agent(const std::string& arguments) {
  return rgbd::test::run_command(std::string(RGBD_BIN_DIR) + "/sensor_agent", arguments);
}

bool mentions(const CommandResult& run, const std::string& part) {
  return run.output.find(part) != std::string::npos;
}

TEST(SensorAgentCli, HelpExitsZeroAndListsTheOptions) {
  const CommandResult run = run_agent("--help");
  EXPECT_EQ(run.exit_code, 0) << run.output;
  for (const char* option : {"--source", "--pace", "--qos", "--depth-codec", "--jpeg-quality",
                             "--record", "--max-frames", "--loop", "--domain", "--dds-xml",
                             "--dds-profile", "--camera", "--log-level", "--config"})
    EXPECT_TRUE(mentions(run, option)) << option << " missing in:\n" << run.output;
}

TEST(SensorAgentCli, BadArgumentsExitTwoWithTheReason) {
  struct Case {
    const char* arguments;
    const char* reason;
  };
  for (const Case& c :
       {Case{"--bogus", "--bogus"}, Case{"--pace slow", "pace"},
        Case{"--depth-codec jpeg", "depth_codec"}, Case{"--jpeg-quality 0", "jpeg_quality"},
        Case{"--source webcam", "oni:FILE"},
        Case{"--source synthetic:garden", "unknown synthetic scene"},
        Case{"--max-frames many", "--max-frames"}, Case{"--domain 999", "--domain"},
        Case{"--log-level loud", "log level"},
        Case{"--source openni2 --pace reliable --qos live", "qos"}}) {
    const CommandResult run = run_agent(c.arguments);
    EXPECT_EQ(run.exit_code, 2) << c.arguments << "\n" << run.output;
    EXPECT_TRUE(mentions(run, c.reason)) << c.arguments << "\n" << run.output;
  }
}

TEST(SensorAgentCli, BadConfigFileExitsTwoNamingTheKey) {
  const fs::path config =
      fs::temp_directory_path() / ("sensor_agent_bad_" + std::to_string(::getpid()) + ".yaml");
  {
    std::ofstream out(config);
    out << "pace: max\ndds:\n  domian: 4\n";
  }
  const CommandResult run = run_agent("--config " + config.string());
  fs::remove(config);
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_TRUE(mentions(run, "dds.domian: unknown key")) << run.output;

  const CommandResult missing = run_agent("--config /nonexistent/agent.yaml");
  EXPECT_EQ(missing.exit_code, 2) << missing.output;
  EXPECT_TRUE(mentions(missing, "/nonexistent/agent.yaml")) << missing.output;
}

TEST(SensorAgentCli, NoOpenNI2DeviceExitsThreeSayingSo) {
  const CommandResult run = run_agent("--source openni2");
  EXPECT_EQ(run.exit_code, 3) << run.output;
  EXPECT_TRUE(mentions(run, "no OpenNI2 device found")) << run.output;
}

TEST(SensorAgentCli, MissingInputsExitThreeNamingThem) {
  for (const std::string path : {"tum:/nonexistent/folder", "oni:/nonexistent/file.oni",
                                 "recording:/nonexistent/file.rgbdrec"}) {
    const CommandResult run = run_agent("--source " + path);
    EXPECT_EQ(run.exit_code, 3) << path << "\n" << run.output;
    EXPECT_TRUE(mentions(run, "/nonexistent/")) << path << "\n" << run.output;
  }
}

TEST(SensorAgentCli, UnwritableRecordingFailsBeforeStreaming) {
  const CommandResult run =
      run_agent("--source synthetic:desk --frames 1 --record /nonexistent/dir/run.rgbdrec");
  EXPECT_EQ(run.exit_code, 1) << run.output;
  EXPECT_TRUE(mentions(run, "cannot create the recording '/nonexistent/dir/run.rgbdrec'"))
      << run.output;
  EXPECT_FALSE(mentions(run, "publishing")) << "DDS was set up first:\n" << run.output;
}

TEST(SensorAgentCli, PrintConfigShowsTheDefaultsWithOverrides) {
  const CommandResult defaults = run_agent("--print-config");
  EXPECT_EQ(defaults.exit_code, 0) << defaults.output;
  EXPECT_EQ(defaults.output, rgbd::agent::AgentConfig{}.to_yaml() + "\n");

  const CommandResult shipped =
      run_agent("--print-config --config " + std::string(RGBD_SOURCE_DIR) +
                "/deploy/config/sensor_agent.yaml --depth-codec rvl");
  EXPECT_EQ(shipped.exit_code, 0) << shipped.output;
  EXPECT_TRUE(mentions(shipped, "depth_codec: rvl")) << shipped.output;
}

}  // namespace

// SIGTERM anywhere (issue 8): during a real run on the fr1 window, each
// process of the chain gets SIGTERM in turn (slam_viewer, map_server,
// slam_server, sensor_agent) while the others still run. Each must exit 0,
// print its counters, and leave complete files: the trajectory parses as TUM
// with one pose per frame processed, the .bt and .ot maps open with OctoMap,
// and no temporary file is left beside them.

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include "common/tum_io.hpp"
#include "tests/e2e/e2e_test.hpp"
#include "tests/process_util.hpp"
#include "tests/test_data.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

using test::kBin;
using test::kFr1;
const std::string& kXml = test::kOneHostXml;

std::chrono::milliseconds wait_for_log(const test::ChildProcess& p, const std::string& text,
                                       std::chrono::milliseconds timeout) {
  const auto start = Clock::now();
  while (Clock::now() - start < timeout) {
    if (p.output().find(text) != std::string::npos)
      return std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - start);
    std::this_thread::sleep_for(20ms);
  }
  return std::chrono::milliseconds(-1);
}

// The first number captured by `pattern` in `text`, or -1.
long long first_number(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(pattern))) return -1;
  return std::stoll(m[1]);
}

std::set<std::string> files_in(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

class SigtermShutdown : public test::ScratchDirTest {
 protected:
  void SetUp() override {
    ScratchDirTest::SetUp();
    fs::create_directories(dir_ / "maps");
    fs::create_directories(dir_ / "out");
  }
  std::unique_ptr<test::ChildProcess> start(const std::string& exe,
                                            const std::vector<std::string>& extra) {
    std::vector<std::string> args = {kBin + "/" + exe, "--domain", domain_, "--dds-xml", kXml};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<test::ChildProcess>(args, path(exe + ".log"));
  }
  // SIGTERM, then the exit code and how long the process took to exit.
  static int terminate(test::ChildProcess& p, const char* name) {
    EXPECT_TRUE(p.running()) << name << " ended before its SIGTERM:\n" << p.output();
    const auto sent = Clock::now();
    p.signal(SIGTERM);
    const int code = p.wait(30s);
    std::printf(
        "%s: exit %d, %lld ms after SIGTERM\n", name, code,
        static_cast<long long>(
            std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - sent).count()));
    return code;
  }
  void expect_trajectory(const std::string& server_log, const std::string& file) {
    const long long frames = first_number(server_log, R"(\nframes (\d+) \(bad)");
    const long long written = first_number(server_log, R"(trajectory: (\d+) poses written)");
    auto trajectory = read_trajectory(file);
    ASSERT_TRUE(trajectory.ok()) << trajectory.error();
    std::printf("slam_server: %lld frames processed, %lld poses reported, %zu in the file\n",
                frames, written, trajectory->size());
    EXPECT_GE(frames, 5) << server_log;
    EXPECT_EQ(static_cast<long long>(trajectory->size()), frames) << server_log;
    EXPECT_EQ(written, frames) << server_log;
  }

  // This test's own domain; serial (CMake), so no other test runs meanwhile.
  const std::string domain_ = "225";
};

TEST_F(SigtermShutdown, EachProcessInTurnExitsCleanlyWithCompleteFiles) {
  RGBD_REQUIRE_DATA(kFr1);
  auto map = start("map_server", {"--map-out", path("maps/map.bt")});
  auto slam = start("slam_server", {"--dds", "--trajectory", path("out/trajectory.txt")});
  auto viewer = start("slam_viewer", {"--port", "0", "--bind", "127.0.0.1"});
  auto agent =
      start("sensor_agent", {"--source", "tum:" + test::data_path(kFr1), "--pace", "recorded"});
  ASSERT_GE(wait_for_log(*slam, "stream starts at frame 0", 60s).count(), 0) << slam->output();
  // The server's first progress report, 2 s in: keyframes have reached the
  // map server and the viewer.
  ASSERT_GE(wait_for_log(*slam, " received (", 30s).count(), 0) << slam->output();

  EXPECT_EQ(terminate(*viewer, "slam_viewer"), 0) << viewer->output();
  // The counters line; how much it saw depends on how soon it matched.
  EXPECT_GE(first_number(viewer->output(), R"(viewer: (\d+) poses)"), 0) << viewer->output();
  EXPECT_GE(first_number(viewer->output(), R"((\d+) status samples)"), 1) << viewer->output();
  std::this_thread::sleep_for(500ms);

  EXPECT_EQ(terminate(*map, "map_server"), 0) << map->output();
  const std::string map_log = map->output();
  EXPECT_GE(first_number(map_log, R"(map: version \d+ \(graph \d+\), (\d+) keyframes)"), 1)
      << map_log;
  EXPECT_NE(map_log.find("map written to " + path("maps/map.bt")), std::string::npos) << map_log;
  {
    octomap::OcTree bt(0.1);
    ASSERT_TRUE(bt.readBinary(path("maps/map.bt"))) << map_log;
    EXPECT_GT(bt.size(), 100u);
    std::unique_ptr<octomap::AbstractOcTree> ot(octomap::AbstractOcTree::read(path("maps/map.ot")));
    ASSERT_NE(ot, nullptr) << map_log;
    const auto* tree = dynamic_cast<const octomap::OcTree*>(ot.get());
    ASSERT_NE(tree, nullptr);
    EXPECT_GT(tree->size(), 100u);
    std::printf("map_server: .bt %zu nodes, .ot %zu nodes\n", bt.size(), tree->size());
  }
  std::this_thread::sleep_for(500ms);

  EXPECT_EQ(terminate(*slam, "slam_server"), 0) << slam->output();
  const std::string slam_log = slam->output();
  EXPECT_NE(slam_log.find("DDS: "), std::string::npos) << slam_log;
  expect_trajectory(slam_log, path("out/trajectory.txt"));
  std::this_thread::sleep_for(500ms);

  // Its consumer left cleanly: the agent goes on sending to nobody until told.
  EXPECT_EQ(terminate(*agent, "sensor_agent"), 0) << agent->output();
  const std::string agent_log = agent->output();
  EXPECT_NE(agent_log.find("sensor_agent: stopped by signal"), std::string::npos) << agent_log;
  EXPECT_GE(first_number(agent_log, R"(frames: read \d+, sent (\d+))"), 5) << agent_log;
  EXPECT_GE(first_number(agent_log, R"(unacknowledged (\d+))"), 1) << agent_log;

  // Nothing half-written or temporary beside the results.
  EXPECT_EQ(files_in(dir_ / "maps"), (std::set<std::string>{"map.bt", "map.ot"}));
  EXPECT_EQ(files_in(dir_ / "out"), (std::set<std::string>{"trajectory.txt"}));
}

// SIGTERM to the agent while the server runs: the agent ends the stream
// (end of stream after its last frame), and the server, left alone, finishes
// it with a pose for every frame the agent sent.
TEST_F(SigtermShutdown, AgentSigtermEndsTheStreamAndTheServerKeepsEveryFrame) {
  RGBD_REQUIRE_DATA(kFr1);
  auto slam = start("slam_server", {"--dds", "--trajectory", path("out/trajectory.txt")});
  auto agent =
      start("sensor_agent", {"--source", "tum:" + test::data_path(kFr1), "--pace", "recorded"});
  ASSERT_GE(wait_for_log(*slam, "stream starts at frame 0", 60s).count(), 0) << slam->output();
  ASSERT_GE(wait_for_log(*slam, " received (", 30s).count(), 0) << slam->output();
  EXPECT_EQ(terminate(*agent, "sensor_agent"), 0) << agent->output();
  const std::string agent_log = agent->output();
  const long long sent = first_number(agent_log, R"(frames: read \d+, sent (\d+))");
  EXPECT_GE(sent, 5) << agent_log;
  // Acknowledged at the DDS level before the agent left: nothing unflushed.
  EXPECT_EQ(agent_log.find("not every frame was acknowledged"), std::string::npos) << agent_log;

  EXPECT_EQ(slam->wait(60s), 0) << slam->output();
  const std::string slam_log = slam->output();
  EXPECT_EQ(first_number(slam_log, R"(\nframes (\d+) \(bad)"), sent) << slam_log;
  expect_trajectory(slam_log, path("out/trajectory.txt"));
  EXPECT_EQ(files_in(dir_ / "out"), (std::set<std::string>{"trajectory.txt"}));
}

}  // namespace
}  // namespace rgbd

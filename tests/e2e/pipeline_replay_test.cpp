// The distributed pipeline for real: sensor_agent replays the fr1 window
// reliably over Fast DDS (one host, private domain) to slam_server --dds.
// No frame may be lost and the trajectory must match the offline run's
// accuracy within 1 mm of ATE.

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <regex>
#include <string>

#include "clients/eval/trajectory_eval.hpp"
#include "common/tum_io.hpp"
#include "tests/process_util.hpp"
#include "tests/test_data.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

const std::string kBin = RGBD_BIN_DIR;
const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
const std::string kFr1 = "rgbd_dataset_freiburg1_xyz";

class PipelineReplay : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("pipeline_replay_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    // A domain of this test's own (ctest runs others in parallel).
    domain_ = std::to_string(201 + ::getpid() % 30);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) std::fprintf(stderr, "shm clean\n");
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
  std::string domain_;
};

// The number after `key` in a "key=value" counter line, or -1.
double counter(const std::string& text, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(key + "=([0-9.]+)"))) return -1;
  return std::stod(m[1]);
}

TEST_F(PipelineReplay, Fr1OverDdsLosesNothingAndMatchesTheOfflineRun) {
  RGBD_REQUIRE_DATA(kFr1);
  const std::string folder = test::data_path(kFr1);

  test::ChildProcess offline(
      {kBin + "/slam_server", "--dataset", folder, "--trajectory", path("offline.txt")},
      path("offline.log"));
  ASSERT_EQ(offline.wait(300s), 0) << offline.output();

  test::ChildProcess server({kBin + "/slam_server", "--dds", "--domain", domain_, "--dds-xml", kXml,
                             "--trajectory", path("dds.txt")},
                            path("server.log"));
  test::ChildProcess agent({kBin + "/sensor_agent", "--source", "tum:" + folder, "--pace",
                            "reliable", "--domain", domain_, "--dds-xml", kXml},
                           path("agent.log"));
  ASSERT_EQ(agent.wait(300s), 0) << agent.output();
  ASSERT_EQ(server.wait(120s), 0) << server.output();

  // Nothing lost: every frame sent, received, accepted and given a pose.
  const std::string server_log = server.output();
  const std::string agent_log = agent.output();
  EXPECT_EQ(counter(agent_log, "frames_sent"), 200) << agent_log;
  EXPECT_NE(server_log.find("DDS: 200 frames received, 0 rejected, 0 missing"), std::string::npos)
      << server_log;
  auto groundtruth = read_trajectory(folder + "/groundtruth.txt");
  auto dds = read_trajectory(path("dds.txt"));
  auto off = read_trajectory(path("offline.txt"));
  ASSERT_TRUE(groundtruth.ok() && dds.ok() && off.ok());
  ASSERT_EQ(dds->size(), 200u);
  ASSERT_EQ(off->size(), 200u);
  for (size_t i = 0; i < dds->size(); ++i) ASSERT_EQ((*dds)[i].stamp_ns, (*off)[i].stamp_ns);

  auto ate_dds = eval::evaluate_ate(*groundtruth, *dds);
  auto ate_off = eval::evaluate_ate(*groundtruth, *off);
  auto between = eval::evaluate_ate(*off, *dds);
  ASSERT_TRUE(ate_dds.ok() && ate_off.ok() && between.ok());
  std::printf(
      "fr1 ATE: over DDS %.2f mm, offline %.2f mm (difference %.2f mm); DDS vs offline "
      "trajectory rmse %.2f mm\n",
      ate_dds->stats.rmse * 1e3, ate_off->stats.rmse * 1e3,
      (ate_dds->stats.rmse - ate_off->stats.rmse) * 1e3, between->stats.rmse * 1e3);
  EXPECT_LE(std::abs(ate_dds->stats.rmse - ate_off->stats.rmse), 0.001);
  EXPECT_LE(ate_dds->stats.rmse, 0.013);
}

// The agent knows its robot (the walking scene's mounting) and sends it with
// every frame: the server maps in that frame with no flag of its own, the
// first camera 0.40 m above the ground and looking 20 deg down.
TEST_F(PipelineReplay, TheAgentsRobotDescriptionGivesTheServersMapFrame) {
  test::ChildProcess server({kBin + "/slam_server", "--dds", "--domain", domain_, "--dds-xml", kXml,
                             "--trajectory", path("walk.txt")},
                            path("walk_server.log"));
  test::ChildProcess agent(
      {kBin + "/sensor_agent", "--source", "synthetic:messor_crawl", "--frames", "30", "--pace",
       "reliable", "--domain", domain_, "--dds-xml", kXml},
      path("walk_agent.log"));
  ASSERT_EQ(agent.wait(300s), 0) << agent.output();
  ASSERT_EQ(server.wait(120s), 0) << server.output();
  EXPECT_NE(agent.output().find("robot 'messor2'"), std::string::npos) << agent.output();
  EXPECT_NE(server.output().find("map frame: robot 'the agent's' (sent by the agent)"),
            std::string::npos)
      << server.output();
  auto walk = read_trajectory(path("walk.txt"));
  ASSERT_TRUE(walk.ok()) << walk.error();
  ASSERT_EQ(walk->size(), 30u);
  const Pose& first = walk->front().T_world_cam;
  EXPECT_NEAR(first.translation().z(), 0.40, 0.005);
  const Eigen::Vector3d ahead = first.linear().col(2);  // the optical axis in the map
  EXPECT_NEAR(std::asin(-ahead.z()) * 180.0 / M_PI, 20.0, 1.0);
}

}  // namespace
}  // namespace rgbd

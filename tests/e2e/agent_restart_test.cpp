// Process death of the agent: sensor_agent streams the real fr1 window at the
// camera's rate to slam_server --dds, is killed with SIGKILL mid-stream, and
// is started again from a later frame. The server must notice within its
// liveliness lease (1 s), keep its map and trajectory, take the new stream
// (a new stream id, sequence numbers from 0 again) and end with both parts in
// one trajectory that still matches the ground truth.

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include "clients/eval/trajectory_eval.hpp"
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
constexpr int kRestartFrame = 100;

class AgentRestart : public test::ScratchDirTest {
 protected:
  std::unique_ptr<test::ChildProcess> agent(const std::string& log,
                                            const std::vector<std::string>& extra) {
    std::vector<std::string> args = {kBin + "/sensor_agent",
                                     "--source",
                                     "tum:" + test::data_path(kFr1),
                                     "--domain",
                                     domain_,
                                     "--dds-xml",
                                     kXml};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<test::ChildProcess>(args, path(log));
  }
  // Serial (CMake): no other test runs meanwhile.
  const std::string domain_ = "226";
};

TEST_F(AgentRestart, KilledAgentIsNoticedAndANewStreamContinuesTheSameMap) {
  RGBD_REQUIRE_DATA(kFr1);
  test::ChildProcess server({kBin + "/slam_server", "--dds", "--domain", domain_, "--dds-xml", kXml,
                             "--trajectory", path("trajectory.txt")},
                            path("server.log"));
  auto first = agent("agent1.log", {"--pace", "recorded", "--qos", "replay"});
  // About 70 frames at 30 Hz, then the agent dies without a word.
  ASSERT_GE(server.wait_for_output("stream starts at frame 0", 60s).count(), 0) << server.output();
  std::this_thread::sleep_for(2300ms);
  ASSERT_TRUE(first->running()) << first->output();
  first->signal(SIGKILL);
  EXPECT_EQ(first->wait(10s), -1);  // killed by the signal
  const auto noticed = server.wait_for_output("liveliness ended", 10s);
  ASSERT_GE(noticed.count(), 0) << server.output();
  std::printf("agent death noticed %lld ms after SIGKILL (liveliness lease 1000 ms)\n",
              static_cast<long long>(noticed.count()));
  EXPECT_LE(noticed.count(), 3000);
  EXPECT_TRUE(server.running()) << "the server must wait for a new stream";

  auto second =
      agent("agent2.log", {"--pace", "reliable", "--start-frame", std::to_string(kRestartFrame)});
  ASSERT_EQ(second->wait(300s), 0) << second->output();
  ASSERT_EQ(server.wait(120s), 0) << server.output();
  const std::string log = server.output();
  EXPECT_NE(log.find("a new agent stream"), std::string::npos) << log;
  EXPECT_NE(log.find("DDS streams: 2 agent stream(s), 1 lost without an end of stream"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("0 rejected"), std::string::npos) << log;

  auto groundtruth = read_trajectory(test::data_path(kFr1) + "/groundtruth.txt");
  auto estimate = read_trajectory(path("trajectory.txt"));
  ASSERT_TRUE(groundtruth.ok() && estimate.ok());
  // Both streams' frames are in the one trajectory: the first run's (about
  // 70) and the second's (frames 100..199).
  EXPECT_GE(estimate->size(), 140u);
  EXPECT_LE(estimate->size(), 200u - kRestartFrame + 100u);
  auto ate = eval::evaluate_ate(*groundtruth, *estimate);
  ASSERT_TRUE(ate.ok()) << ate.error();
  std::printf("trajectory across the restart: %zu poses, ATE %.1f mm\n", estimate->size(),
              ate->stats.rmse * 1e3);
  EXPECT_LE(ate->stats.rmse, 0.03);
}

}  // namespace
}  // namespace rgbd

// Process death of the SLAM server (issue 8): slam_server --dds is killed with
// SIGKILL while sensor_agent streams the real fr1 window to it. For each pace
// that matters on the robot the agent must not hang (it ends by itself, or on
// SIGTERM, within a bounded time, with a line that says why), must not grow
// its memory while nobody takes its frames, and must count the frames no
// consumer acknowledged. At the camera's rate on live QoS it goes on, and a
// restarted server takes the stream up again.

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <vector>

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
// Growth of the agent's resident memory allowed after the kill: the replay
// writer's history (32 frames of ~200 kB) filling up with frames nobody
// acknowledges, and allocator slack. A leak of every unsent frame would pass
// it within a few seconds at 6 MB/s.
constexpr long kRssGrowthBoundKb = 16 * 1024;

// Resident memory of a process in kB (VmRSS), or -1 once it is gone.
long rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

long long ms_since(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t).count();
}

// Time until `text` appears in the process's log, or -1 ms.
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

struct Acks {
  bool found = false;
  uint64_t acked = 0;
  uint64_t sent = 0;
  uint64_t unacked = 0;
  uint64_t silences = 0;
};

// The agent's summary line "acknowledged by a consumer: A of S sent, ...".
Acks parse_acks(const std::string& log) {
  static const std::regex re(
      R"(acknowledged by a consumer: (\d+) of (\d+) sent, unacknowledged (\d+) \(consumer silent (\d+))");
  Acks a;
  std::smatch m;
  if (!std::regex_search(log, m, re)) return a;
  a.found = true;
  a.acked = std::stoull(m[1]);
  a.sent = std::stoull(m[2]);
  a.unacked = std::stoull(m[3]);
  a.silences = std::stoull(m[4]);
  return a;
}

// RSS samples of a process from the kill on.
struct RssTrace {
  long at_kill = -1;
  long max_after = -1;
  long first_second = -1;  // the highest sample in the first second after the kill
  long last = -1;
  int samples = 0;
};

class ServerDeath : public test::ScratchDirTest {
 protected:
  std::unique_ptr<test::ChildProcess> server(const std::string& log,
                                             const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {
        kBin + "/slam_server", "--dds", "--domain",     domain_,
        "--dds-xml",           kXml,    "--trajectory", path(log + ".txt")};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<test::ChildProcess>(args, path(log + ".log"));
  }
  std::unique_ptr<test::ChildProcess> agent(const std::vector<std::string>& extra) {
    std::vector<std::string> args = {kBin + "/sensor_agent",
                                     "--source",
                                     "tum:" + test::data_path(kFr1),
                                     "--domain",
                                     domain_,
                                     "--dds-xml",
                                     kXml};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<test::ChildProcess>(args, path("agent.log"));
  }
  // Streams until the server's first progress report (2 s after the stream
  // started: about 60 frames at 30 Hz on an idle machine), then SIGKILLs it.
  // Live QoS may lose the frames sent before the match: any first frame.
  Clock::time_point stream_then_kill(test::ChildProcess& server, test::ChildProcess& agent,
                                     long* rss_before) {
    EXPECT_GE(wait_for_log(server, "stream starts at frame", 60s).count(), 0) << server.output();
    EXPECT_GE(wait_for_log(server, " received (", 30s).count(), 0) << server.output();
    EXPECT_TRUE(agent.running()) << agent.output();
    *rss_before = rss_kb(agent.pid());
    server.signal(SIGKILL);
    const auto killed = Clock::now();
    EXPECT_EQ(server.wait(10s), -1);  // killed by the signal
    return killed;
  }
  // Samples the agent's RSS every 100 ms for `span` or until it exits.
  static RssTrace sample_rss(const test::ChildProcess& agent, Clock::time_point killed,
                             long at_kill, std::chrono::milliseconds span) {
    RssTrace t;
    t.at_kill = at_kill;
    while (Clock::now() - killed < span) {
      const long kb = rss_kb(agent.pid());
      // A zombie (exited, not reaped) has no VmRSS line.
      if (kb < 0) break;
      ++t.samples;
      t.max_after = std::max(t.max_after, kb);
      if (Clock::now() - killed < 1s) t.first_second = std::max(t.first_second, kb);
      t.last = kb;
      std::this_thread::sleep_for(100ms);
    }
    return t;
  }
  static void report(const char* what, const RssTrace& t) {
    std::printf(
        "%s: agent RSS %ld kB at the kill, max %ld kB after (+%ld kB), last %ld kB, %d "
        "samples\n",
        what, t.at_kill, t.max_after, t.max_after - t.at_kill, t.last, t.samples);
  }

  // This test's own domain; serial (CMake), so no other test runs meanwhile.
  const std::string domain_ = "224";
};

// Camera rate on the replay QoS (the default for a TUM folder): the writer's
// history fills with frames the dead reader never acknowledges, one write
// blocks for its max_blocking (10 s), and the agent gives up (exit 1) saying
// why, instead of waiting for good.
TEST_F(ServerDeath, RecordedPaceReplayEndsWithinBoundsWhenTheServerIsKilled) {
  RGBD_REQUIRE_DATA(kFr1);
  auto slam = server("server");
  auto a = agent({"--pace", "recorded"});
  long before = 0;
  const auto killed = stream_then_kill(*slam, *a, &before);
  const RssTrace rss = sample_rss(*a, killed, before, 30s);
  const int code = a->wait(30s);
  const long long ended_ms = ms_since(killed);
  const std::string log = a->output();
  report("recorded pace, replay QoS", rss);
  std::printf("recorded pace, replay QoS: agent ended %lld ms after the SIGKILL, exit %d\n",
              ended_ms, code);
  EXPECT_EQ(code, 1) << log;  // a runtime failure: the consumer took no more frames
  EXPECT_LE(ended_ms, 20'000) << log;
  EXPECT_NE(log.find("write timed out on rgbd/frames"), std::string::npos) << log;
  EXPECT_NE(log.find("no acknowledgement from the consumer for"), std::string::npos) << log;
  const Acks acks = parse_acks(log);
  ASSERT_TRUE(acks.found) << log;
  std::printf("recorded pace, replay QoS: %llu sent, %llu acknowledged, %llu unacknowledged\n",
              static_cast<unsigned long long>(acks.sent),
              static_cast<unsigned long long>(acks.acked),
              static_cast<unsigned long long>(acks.unacked));
  EXPECT_GE(acks.acked, 5u) << log;    // the server took the first ~2 s
  EXPECT_GE(acks.unacked, 1u) << log;  // what it never took is counted
  EXPECT_EQ(acks.acked + acks.unacked, acks.sent);
  ASSERT_GT(rss.samples, 5);
  EXPECT_LE(rss.max_after - rss.at_kill, kRssGrowthBoundKb);
}

// Reliable pace: at most --ack-window frames in flight, so nothing piles up;
// the agent reports the silent consumer within ~2 s and fails after its ack
// timeout.
TEST_F(ServerDeath, ReliablePaceReportsTheSilentServerAndEndsAfterTheAckTimeout) {
  RGBD_REQUIRE_DATA(kFr1);
  auto slam = server("server");
  auto a = agent({"--pace", "reliable", "--ack-timeout", "5"});
  long before = 0;
  const auto killed = stream_then_kill(*slam, *a, &before);
  const auto noticed = wait_for_log(*a, "no frame acknowledgement from the consumer", 10s);
  const RssTrace rss = sample_rss(*a, killed, before, 20s);
  const int code = a->wait(20s);
  const long long ended_ms = ms_since(killed);
  const std::string log = a->output();
  report("reliable pace", rss);
  std::printf(
      "reliable pace: silence reported %lld ms after the SIGKILL, agent ended %lld ms "
      "after it, exit %d\n",
      static_cast<long long>(noticed.count()), ended_ms, code);
  ASSERT_GE(noticed.count(), 0) << log;
  EXPECT_LE(noticed.count(), 4000) << log;
  EXPECT_EQ(code, 1) << log;
  // 5 s without acks, then at most 2 s of flushing.
  EXPECT_LE(ended_ms, 10'000) << log;
  EXPECT_NE(log.find("no frame acknowledgement for 5.0 s"), std::string::npos) << log;
  const Acks acks = parse_acks(log);
  ASSERT_TRUE(acks.found) << log;
  EXPECT_GE(acks.acked, 5u) << log;
  // Never more than the window (4) in flight.
  EXPECT_GE(acks.unacked, 1u) << log;
  EXPECT_LE(acks.unacked, 4u) << log;
  EXPECT_EQ(acks.silences, 1u) << log;
  ASSERT_GT(rss.samples, 5);
  EXPECT_LE(rss.max_after - rss.at_kill, kRssGrowthBoundKb);
}

// Camera rate on live QoS (the robot's camera): the agent keeps its rate and
// its memory, reports the silent consumer, and a new server picks the stream
// up; SIGTERM then ends the agent cleanly.
TEST_F(ServerDeath, LivePaceGoesOnAndARestartedServerTakesTheStreamUp) {
  RGBD_REQUIRE_DATA(kFr1);
  auto slam = server("server", {"--frames-qos", "live"});
  auto a = agent({"--pace", "recorded", "--qos", "live", "--loop"});
  long before = 0;
  const auto killed = stream_then_kill(*slam, *a, &before);
  const RssTrace rss = sample_rss(*a, killed, before, 5s);
  const auto noticed_after_kill = [&] {
    const std::string log = a->output();
    return log.find("no frame acknowledgement from the consumer") != std::string::npos;
  }();
  EXPECT_TRUE(noticed_after_kill) << a->output();
  ASSERT_TRUE(a->running()) << a->output();
  report("live QoS, camera rate", rss);
  ASSERT_GT(rss.samples, 30);
  EXPECT_LE(rss.max_after - rss.at_kill, kRssGrowthBoundKb);
  // No trend once the first second is over.
  EXPECT_LE(rss.last - rss.first_second, 2048) << "RSS kept growing while nobody took frames";

  const auto restarted = Clock::now();
  auto second = server("server2", {"--frames-qos", "live"});
  const auto resumed = wait_for_log(*a, "the consumer acknowledges frames again", 30s);
  std::printf("live QoS: acks again %lld ms after the new server started\n",
              static_cast<long long>(resumed.count()));
  ASSERT_GE(resumed.count(), 0) << a->output() << second->output();
  const std::string server_log = second->output();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(server_log, m, std::regex(R"(stream starts at frame (\d+))")))
      << server_log;
  // At least 7 s into the stream (2 s served, 5 s without a server).
  EXPECT_GT(std::stoull(m[1]), 30u) << "the new server takes the running stream, not frame 0";
  std::this_thread::sleep_for(1s);

  a->signal(SIGTERM);
  const auto term = Clock::now();
  EXPECT_EQ(a->wait(10s), 0) << a->output();
  const long long stop_ms = ms_since(term);
  std::printf("live QoS: agent exited %lld ms after SIGTERM (%lld ms after the restart)\n", stop_ms,
              static_cast<long long>(ms_since(restarted)));
  // At most 2 s to get the end of stream out, plus start-up slack under load.
  EXPECT_LE(stop_ms, 8000);
  const std::string log = a->output();
  const Acks acks = parse_acks(log);
  ASSERT_TRUE(acks.found) << log;
  std::printf("live QoS: %llu sent, %llu acknowledged, %llu unacknowledged, silent %llu time(s)\n",
              static_cast<unsigned long long>(acks.sent),
              static_cast<unsigned long long>(acks.acked),
              static_cast<unsigned long long>(acks.unacked),
              static_cast<unsigned long long>(acks.silences));
  // The 5 s without a server at 30 Hz: ~150 frames nobody took.
  EXPECT_GE(acks.unacked, 30u) << log;
  EXPECT_EQ(acks.silences, 1u) << log;
  EXPECT_EQ(acks.acked + acks.unacked, acks.sent);
  // The end of the stream lets the new server finish by itself.
  EXPECT_EQ(second->wait(30s), 0) << second->output();
}

}  // namespace
}  // namespace rgbd

// Process death of the map server: sensor_agent streams the real fr1 window
// at the camera's rate through slam_server --dds to map_server, which
// autosaves twice a second. The map server is killed with SIGKILL mid-run
// and started again with --resume: it must answer planners from its last
// autosave at once, take the keyframes of the SLAM server's history that
// the autosave already holds without integrating them again, integrate the
// rest, and end with every keyframe of the session exactly once.

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <thread>

#include "clients/planner/planner_client.hpp"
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

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// The first number after `label` in `text`, or -1.
long long number_after(const std::string& text, const std::string& label) {
  const size_t at = text.rfind(label);
  if (at == std::string::npos) return -1;
  return std::atoll(text.c_str() + at + label.size());
}

class MapRecovery : public test::ScratchDirTest {
 protected:
  void SetUp() override {
    ScratchDirTest::SetUp();
    std::ofstream(path("map.yaml"))
        << "autosave: {path: " << path("auto.ot") << ", period_s: 0.5}\n";
  }
  std::unique_ptr<test::ChildProcess> map_server(const std::string& log,
                                                 const std::vector<std::string>& extra) const {
    std::vector<std::string> args = {
        kBin + "/map_server", "--config", path("map.yaml"), "--domain", domain_, "--dds-xml", kXml};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<test::ChildProcess>(args, path(log));
  }
  std::unique_ptr<planner::PlannerClient> client() const {
    planner::ClientOptions o;
    o.dds_xml = kXml;
    o.domain = static_cast<uint32_t>(std::stoul(domain_));
    o.timeout = 500ms;
    auto c = planner::PlannerClient::connect(o);
    EXPECT_TRUE(c.ok()) << c.error();
    return c.ok() ? std::move(c.value()) : nullptr;
  }
  // Serial (CMake): no other test runs meanwhile.
  const std::string domain_ = "227";
};

TEST_F(MapRecovery, KilledMapServerResumesFromItsAutosaveAndIntegratesNoKeyframeTwice) {
  RGBD_REQUIRE_DATA(kFr1);
  auto first = map_server("map_first.log", {});
  test::ChildProcess server({kBin + "/slam_server", "--dds", "--domain", domain_, "--dds-xml", kXml,
                             "--trajectory", path("trajectory.txt")},
                            path("server.log"));
  test::ChildProcess agent({kBin + "/sensor_agent", "--source", "tum:" + test::data_path(kFr1),
                            "--pace", "recorded", "--domain", domain_, "--dds-xml", kXml},
                           path("agent.log"));
  auto planner = client();
  ASSERT_TRUE(planner);
  ASSERT_TRUE(planner->wait_for_server(30s)) << first->output();

  // Let a few keyframes in and an autosave after them, then kill it.
  uint64_t before = 0;
  for (int i = 0; i < 300 && before < 3; ++i) {
    std::this_thread::sleep_for(50ms);
    if (auto s = planner->summary(); s.ok()) before = s->keyframes;
  }
  ASSERT_GE(before, 3u) << first->output();
  std::this_thread::sleep_for(1200ms);
  ASSERT_TRUE(fs::exists(path("auto.ot.state")));
  first->signal(SIGKILL);
  ASSERT_EQ(first->wait(10s), -1);
  ASSERT_TRUE(agent.running()) << "the stream must outlast the kill:\n" << agent.output();

  const auto restart = Clock::now();
  auto second = map_server("map_second.log", {"--resume", "--map-out", path("map.bt")});
  auto fresh = client();
  ASSERT_TRUE(fresh);
  const bool fresh_matched = fresh->wait_for_server(30s);
  const double fresh_ms = ms_since(restart);
  ASSERT_TRUE(fresh_matched) << second->output();
  // Queries are answered from the autosave before any keyframe is back.
  double answered_ms = -1.0;
  uint64_t resumed_keyframes = 0;
  while (ms_since(restart) < 30000.0) {
    if (auto s = planner->summary(); s.ok() && s->tree_nodes > 0) {
      answered_ms = ms_since(restart);
      resumed_keyframes = s->keyframes;
      break;
    }
  }
  ASSERT_GE(answered_ms, 0.0) << second->output();
  EXPECT_GE(resumed_keyframes, before);
  const double waiting_from_ms = ms_since(restart);
  const auto back = second->wait_for_output("every resumed keyframe is back", 30s);
  ASSERT_GE(back.count(), 0) << second->output();
  const double back_ms = waiting_from_ms + static_cast<double>(back.count());

  ASSERT_EQ(agent.wait(120s), 0) << agent.output();
  ASSERT_EQ(server.wait(120s), 0) << server.output();
  const long long published = number_after(server.output(), " poses, ");
  ASSERT_GT(published, 0) << server.output();
  // slam_server left after the map server acknowledged keyframes and graph;
  // let the worker integrate them.
  for (int i = 0; i < 200; ++i) {
    auto s = planner->summary();
    if (s.ok() && s->keyframes == static_cast<uint64_t>(published) && s->version.graph_version > 0)
      break;
    std::this_thread::sleep_for(50ms);
  }
  const double caught_up_ms = ms_since(restart);
  // The map still answers, and a ray straight ahead of the first camera
  // hits the scene about a metre away.
  RayQuery ahead;
  ahead.direction = {0, 0, 1};
  ahead.max_range_m = 4.0;
  auto ray = planner->cast_ray(ahead);
  ASSERT_TRUE(ray.ok()) << ray.error();
  EXPECT_EQ(ray->outcome, RayOutcome::kHit);

  second->signal(SIGTERM);
  ASSERT_EQ(second->wait(60s), 0) << second->output();
  const std::string out = second->output();
  std::smatch m;
  const std::regex summary(
      R"(map: version \d+ \(graph (\d+)\), (\d+) keyframes \((\d+) integrated here, (\d+) resumed and back, (\d+) awaited, (\d+) missing\))");
  ASSERT_TRUE(std::regex_search(out, m, summary)) << out;
  const long long graph = std::stoll(m[1]), total = std::stoll(m[2]), integrated = std::stoll(m[3]),
                  restored = std::stoll(m[4]), awaited = std::stoll(m[5]),
                  missing = std::stoll(m[6]);
  EXPECT_GT(graph, 0);
  EXPECT_EQ(total, published) << "every keyframe of the session is in the map";
  EXPECT_EQ(integrated + restored, published) << "each one exactly once";
  EXPECT_GE(restored, static_cast<long long>(before));
  EXPECT_EQ(awaited, 0);
  EXPECT_EQ(missing, 0);
  EXPECT_NE(out.find("rejected: none"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(path("map.bt")));
  const std::string convert =
      "convert_octree " + path("map.bt") + " " + path("converted.ot") + " >/dev/null 2>&1";
  EXPECT_EQ(std::system(convert.c_str()), 0);

  std::printf(
      "[ figures ] map_server killed with %llu keyframes in the map; restarted with --resume: "
      "a new planner matched after %.0f ms, the running planner's first answer after %.0f ms (%llu "
      "keyframes in the map by then), every resumed keyframe's "
      "cloud back after %.0f ms; at the end %lld keyframes: %lld resumed, %lld integrated after "
      "the restart (settled %.0f ms after the restart, the stream included)\n",
      static_cast<unsigned long long>(before), fresh_ms, answered_ms,
      static_cast<unsigned long long>(resumed_keyframes), back_ms, total, restored, integrated,
      caught_up_ms);
}

}  // namespace
}  // namespace rgbd

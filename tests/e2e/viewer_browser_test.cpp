// The viewer in real browsers during a real run: sensor_agent (fr1) ->
// slam_server -> map_server, two slam_viewer processes, and headless
// Chromium pages (two on one viewer, one on the other) driven through
// chromedriver. The pages must show the live trajectory, the keyframe clouds
// and the OctoMap voxels while the run goes on, and agree with their viewer
// at the end. A viewer that joins mid-run gets the DDS history; a page that
// joins after the run gets the whole state in its snapshot.

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/process_util.hpp"
#include "tests/test_data.hpp"
#include "tests/web_client.hpp"
#include "tests/webdriver.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using nlohmann::json;

const std::string kBin = RGBD_BIN_DIR;
const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
const std::string kFr1 = "rgbd_dataset_freiburg1_xyz";
constexpr int kFrames = 120;

const char* kReadState = "return window.rgbdViewer ? JSON.stringify(window.rgbdViewer) : null;";

class ViewerBrowser : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("viewer_browser_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) std::fprintf(stderr, "shm clean\n");
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  std::unique_ptr<test::ChildProcess> viewer(const std::string& name, uint16_t port) {
    return std::make_unique<test::ChildProcess>(
        std::vector<std::string>{kBin + "/slam_viewer", "--name", name, "--port",
                                 std::to_string(port), "--domain", domain_, "--dds-xml", kXml},
        path(name + ".log"));
  }

  static bool wait_http(uint16_t port, std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (test::http_get(port, "/api/state").status == 200) return true;
      std::this_thread::sleep_for(100ms);
    }
    return false;
  }

  json page_state(test::ChromeDriver& driver, const std::string& session) {
    auto value = driver.execute(session, kReadState);
    if (!value || !value->is_string()) return json();
    return json::parse(value->get<std::string>());
  }

  // Polls a page until `done` holds for its state; the last state seen.
  template <typename Pred>
  json wait_page(test::ChromeDriver& driver, const std::string& session, Pred done,
                 std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    json state;
    while (std::chrono::steady_clock::now() < deadline) {
      state = page_state(driver, session);
      if (!state.is_null() && done(state)) return state;
      std::this_thread::sleep_for(200ms);
    }
    return state;
  }

  fs::path dir_;
  // Serial (CMake): no other test runs meanwhile, so sharing 201..230 with
  // pipeline_replay_test (also serial) cannot cross.
  const std::string domain_ = "229";
};

TEST_F(ViewerBrowser, PagesShowTrajectoryCloudsAndVoxelsDuringARealRun) {
  RGBD_REQUIRE_DATA(kFr1);
  std::string why;
  auto driver = test::ChromeDriver::start(path("chromedriver.log"), &why);
  ASSERT_TRUE(driver) << why;

  const uint16_t port_a = test::free_tcp_port(), port_b = test::free_tcp_port();
  auto viewer_a = viewer("viewer_a", port_a);
  auto viewer_b = viewer("viewer_b", port_b);
  test::ChildProcess mapper(
      {kBin + "/map_server", "--domain", domain_, "--dds-xml", kXml, "--map-out", path("map.bt")},
      path("map.log"));
  test::ChildProcess server({kBin + "/slam_server", "--dds", "--domain", domain_, "--dds-xml", kXml,
                             "--trajectory", path("trajectory.txt")},
                            path("server.log"));
  ASSERT_TRUE(wait_http(port_a, 30s)) << viewer_a->output();
  ASSERT_TRUE(wait_http(port_b, 30s)) << viewer_b->output();

  // Two browsers on viewer A, one on viewer B, all before the run starts.
  std::vector<std::string> sessions;
  for (uint16_t port : {port_a, port_a, port_b}) {
    const std::string s = driver->new_session(&why);
    ASSERT_FALSE(s.empty()) << why << "\n" << driver->output();
    ASSERT_TRUE(driver->navigate(s, "http://127.0.0.1:" + std::to_string(port) + "/"))
        << driver->last_error();
    sessions.push_back(s);
  }
  for (const std::string& s : sessions) {
    const json state = wait_page(
        *driver, s, [](const json& j) { return j.value("snapshotDone", false); }, 30s);
    ASSERT_TRUE(state.value("connected", false)) << state.dump();
  }

  test::ChildProcess agent({kBin + "/sensor_agent", "--source", "tum:" + test::data_path(kFr1),
                            "--pace", "recorded", "--qos", "replay", "--max-frames",
                            std::to_string(kFrames), "--domain", domain_, "--dds-xml", kXml},
                           path("agent.log"));
  // While the agent streams, every page sees the trajectory grow and the
  // first voxels: the view is live, not a replay at the end.
  for (const std::string& s : sessions) {
    const json live = wait_page(
        *driver, s,
        [](const json& j) { return j.value("poses", 0) >= 10 && j.value("voxels", 0) > 0; }, 60s);
    EXPECT_GE(live.value("poses", 0), 10) << live.dump();
    EXPECT_GT(live.value("voxels", 0), 0) << live.dump();
    EXPECT_TRUE(agent.running()) << "the run ended before the page showed it live";
  }
  // A third viewer process joins mid-run.
  const uint16_t port_c = test::free_tcp_port();
  auto viewer_c = viewer("viewer_c", port_c);
  ASSERT_TRUE(wait_http(port_c, 30s)) << viewer_c->output();
  ASSERT_EQ(agent.wait(120s), 0) << agent.output();
  ASSERT_EQ(server.wait(120s), 0) << server.output();

  // At the end each page shows what its viewer holds: every pose, every
  // keyframe cloud, the final voxel set of the map.
  auto viewer_state = [&](uint16_t port) {
    return json::parse(test::http_get(port, "/api/state").body);
  };
  for (size_t i = 0; i < sessions.size(); ++i) {
    const uint16_t port = i < 2 ? port_a : port_b;
    // The map server publishes its last update within its period (0.5 s)
    // once integration is done; wait for the viewer to settle.
    json v = viewer_state(port);
    for (int k = 0; k < 100; ++k) {
      std::this_thread::sleep_for(200ms);
      const json next = viewer_state(port);
      if (next["map_version"] == v["map_version"] && next["keyframes"] == v["keyframes"] &&
          next["map_version"].get<uint64_t>() > 0 && k > 10)
        break;
      v = next;
    }
    const json page = wait_page(
        *driver, sessions[i],
        [&](const json& j) {
          return j.value("poses", 0) == v["poses"].get<int>() &&
                 j.value("keyframes", 0) == v["keyframes"].get<int>() &&
                 j.value("voxels", 0) == v["voxels"].get<int>() &&
                 j.value("mapVersion", 0) == v["map_version"].get<int>();
        },
        30s);
    SCOPED_TRACE("page " + std::to_string(i) + ": " + page.dump().substr(0, 600));
    EXPECT_GE(v["poses"].get<int>(), kFrames * 9 / 10) << v.dump();  // best-effort poses, one host
    EXPECT_GE(v["keyframes"].get<int>(), 5) << v.dump();
    EXPECT_GT(v["voxels"].get<int>(), 1000) << v.dump();
    EXPECT_EQ(v["map_gaps"].get<int>(), 0) << v.dump();
    EXPECT_EQ(page.value("poses", -1), v["poses"].get<int>());
    EXPECT_EQ(page.value("keyframes", -1), v["keyframes"].get<int>());
    EXPECT_EQ(page.value("voxels", -1), v["voxels"].get<int>());
    EXPECT_EQ(page.value("mapVersion", -1), v["map_version"].get<int>());
    EXPECT_GT(page.value("cloudPoints", 0), 1000);
    EXPECT_TRUE(page["errors"].empty()) << page["errors"].dump();
    EXPECT_EQ(page.value("hellos", 0), 1);  // never resynced
    EXPECT_TRUE(page.value("webgl", false));
    EXPECT_GT(page.value("renderedFrames", 0), 0);
  }
  EXPECT_EQ(viewer_state(port_a)["browsers"], 2);
  EXPECT_EQ(viewer_state(port_b)["browsers"], 1);
  ASSERT_TRUE(driver->screenshot(sessions[0], path("viewer_a.png")));
  std::printf("screenshot: %s\n", path("viewer_a.png").c_str());

  // A page that joins after the run gets the whole state in its snapshot.
  const json b_state = viewer_state(port_b);
  const std::string late = driver->new_session(&why);
  ASSERT_FALSE(late.empty()) << why;
  ASSERT_TRUE(driver->navigate(late, "http://127.0.0.1:" + std::to_string(port_b) + "/"));
  const json late_page = wait_page(
      *driver, late,
      [&](const json& j) {
        return j.value("snapshotDone", false) &&
               j.value("voxels", 0) == b_state["voxels"].get<int>();
      },
      30s);
  EXPECT_EQ(late_page.value("poses", -1), b_state["poses"].get<int>());
  EXPECT_EQ(late_page.value("keyframes", -1), b_state["keyframes"].get<int>());
  EXPECT_EQ(late_page.value("voxels", -1), b_state["voxels"].get<int>());

  // Viewer C joined mid-run: DDS history gave it every keyframe and the map
  // (poses are live only, so its trajectory starts late).
  json c_state = viewer_state(port_c);
  EXPECT_EQ(c_state["keyframes"], b_state["keyframes"]) << c_state.dump();
  EXPECT_EQ(c_state["voxels"], b_state["voxels"]) << c_state.dump();
  EXPECT_EQ(c_state["map_version"], b_state["map_version"]) << c_state.dump();
  EXPECT_LT(c_state["poses"].get<int>(), b_state["poses"].get<int>()) << c_state.dump();
  EXPECT_EQ(c_state["map_gaps"], 0) << c_state.dump();

  driver.reset();
  mapper.signal(SIGTERM);
  EXPECT_EQ(mapper.wait(60s), 0) << mapper.output();
  for (auto* v : {viewer_a.get(), viewer_b.get(), viewer_c.get()}) {
    v->signal(SIGTERM);
    EXPECT_EQ(v->wait(20s), 0) << v->output();
    EXPECT_NE(v->output().find("browsers:"), std::string::npos) << v->output();
  }
}

}  // namespace
}  // namespace rgbd

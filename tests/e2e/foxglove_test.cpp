// slam_viewer's Foxglove WebSocket endpoint during a real run: sensor_agent
// (fr1) -> slam_server -> map_server, one slam_viewer, and a Node.js client
// built on @foxglove/ws-protocol (clients/viewer/foxglove/foxglove_check.js)
// that subscribes to every channel before the run and decodes every message
// with protobufjs against the schemas the server advertised. At the end the
// client must hold what the viewer holds (/api/state): as many transforms as
// poses and the same last pose, one cloud per keyframe, the voxel count.
// A client joining after the run gets the same state at once.

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "tests/e2e/e2e_test.hpp"
#include "tests/process_util.hpp"
#include "tests/test_data.hpp"
#include "tests/web_client.hpp"
#include "tests/webdriver.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using nlohmann::json;

using test::kBin;
using test::kFr1;
const std::string kXml = test::kOneHostXml;
const std::string kSource = RGBD_SOURCE_DIR;
const std::string kClient = kSource + "/clients/viewer/foxglove/foxglove_check.js";
constexpr int kFrames = 120;
const std::vector<std::string> kTopics = {"/slam/keyframe_image", "/tf",         "/slam/trajectory",
                                          "/slam/keyframe_cloud", "/map/voxels", "/status"};

class FoxgloveEndpoint : public test::ScratchDirTest {
 protected:
  std::unique_ptr<test::ChildProcess> client(const std::string& name, uint16_t port,
                                             std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"/usr/bin/env",
                                     "node",
                                     kClient,
                                     "--url",
                                     "ws://127.0.0.1:" + std::to_string(port) + "/foxglove",
                                     "--out",
                                     path(name + ".json")};
    args.insert(args.end(), extra.begin(), extra.end());
    return std::make_unique<test::ChildProcess>(args, path(name + ".log"));
  }

  json read_seen(const std::string& name) const {
    std::ifstream in(path(name + ".json"));
    if (!in) return json();
    std::stringstream text;
    text << in.rdbuf();
    return json::parse(text.str(), nullptr, false);
  }

  // Polls a client's file until `done` holds; the last content seen.
  template <typename Pred>
  json wait_seen(const std::string& name, Pred done, std::chrono::seconds timeout) const {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    json seen;
    while (std::chrono::steady_clock::now() < deadline) {
      seen = read_seen(name);
      if (seen.is_object() && done(seen)) return seen;
      std::this_thread::sleep_for(200ms);
    }
    return seen;
  }

  static bool wait_http(uint16_t port, std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (test::http_get(port, "/api/state").status == 200) return true;
      std::this_thread::sleep_for(100ms);
    }
    return false;
  }

  static void expect_same_pose(const json& fox, const json& viewer) {
    ASSERT_TRUE(fox.is_object()) << fox.dump();
    ASSERT_TRUE(viewer.is_object()) << viewer.dump();
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(fox["p"][i].get<double>(), viewer["p"][i].get<double>(), 1e-6);
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(fox["q"][i].get<double>(), viewer["q"][i].get<double>(), 1e-6);
  }

  const std::string domain_ = "211";
};

TEST_F(FoxgloveEndpoint, ClientSeesTheRunAndALateClientGetsTheState) {
  RGBD_REQUIRE_DATA(kFr1);
  ASSERT_TRUE(fs::is_directory(kSource + "/clients/viewer/foxglove/node_modules/@foxglove"))
      << "run `npm ci` in clients/viewer/foxglove (deploy/install_deps.sh)";
  const uint16_t port = test::free_tcp_port();
  test::ChildProcess viewer({kBin + "/slam_viewer", "--port", std::to_string(port), "--domain",
                             domain_, "--dds-xml", kXml},
                            path("viewer.log"));
  test::ChildProcess mapper(
      {kBin + "/map_server", "--domain", domain_, "--dds-xml", kXml, "--map-out", path("map.bt")},
      path("map.log"));
  test::ChildProcess server({kBin + "/slam_server", "--dds", "--domain", domain_, "--dds-xml", kXml,
                             "--trajectory", path("trajectory.txt")},
                            path("server.log"));
  ASSERT_TRUE(wait_http(port, 30s)) << "the viewer's HTTP port\n" << viewer.output();

  // The live client connects and subscribes to every channel before the run.
  auto live = client("live", port);
  const json ready = wait_seen(
      "live",
      [](const json& s) {
        return s.value("connected", false) && s["channels"].size() == kTopics.size() &&
               s["serverInfo"].is_object();
      },
      30s);
  ASSERT_TRUE(ready.is_object() && ready.value("connected", false))
      << "the Foxglove client's connection and advertise\n"
      << live->output() << "\n"
      << viewer.output();
  EXPECT_EQ(ready["subprotocol"], "foxglove.websocket.v1");

  test::ChildProcess agent({kBin + "/sensor_agent", "--source", "tum:" + test::data_path(kFr1),
                            "--pace", "recorded", "--qos", "replay", "--max-frames",
                            std::to_string(kFrames), "--domain", domain_, "--dds-xml", kXml},
                           path("agent.log"));
  // Live, not a replay at the end: transforms and voxels while the agent streams.
  const json during = wait_seen(
      "live",
      [](const json& s) {
        return s["transform"]["count"].get<int>() >= 10 && s["voxels"]["count"].get<int>() > 0;
      },
      90s);
  EXPECT_GE(during["transform"]["count"].get<int>(), 10) << during.dump().substr(0, 2000);
  EXPECT_TRUE(agent.running()) << "the run ended before the Foxglove client saw it live";
  ASSERT_EQ(agent.wait(120s), 0) << agent.output();
  ASSERT_EQ(server.wait(120s), 0) << server.output();

  // The map server publishes its last update within its period once
  // integration is done: wait for the viewer to settle.
  auto viewer_state = [&] { return json::parse(test::http_get(port, "/api/state").body); };
  json v = viewer_state();
  for (int k = 0; k < 150; ++k) {
    std::this_thread::sleep_for(200ms);
    const json next = viewer_state();
    if (next["map_version"] == v["map_version"] && next["keyframes"] == v["keyframes"] &&
        next["map_version"].get<uint64_t>() > 0 && k > 10)
      break;
    v = next;
  }
  const int poses = v["poses"].get<int>(), keyframes = v["keyframes"].get<int>(),
            voxels = v["voxels"].get<int>();
  ASSERT_GE(poses, kFrames * 9 / 10) << v.dump();
  ASSERT_GE(keyframes, 5) << v.dump();
  ASSERT_GT(voxels, 1000) << v.dump();

  const json seen = wait_seen(
      "live",
      [&](const json& s) {
        return s["transform"]["count"] == poses && s["clouds"]["distinct"] == keyframes &&
               s["voxels"]["lastPoints"] == voxels && s["trajectory"]["lastPoses"] == poses;
      },
      30s);
  SCOPED_TRACE("live client: " + seen.dump().substr(0, 3000));
  SCOPED_TRACE("viewer: " + v.dump());
  EXPECT_TRUE(seen["schemaErrors"].empty());
  EXPECT_TRUE(seen["decodeErrors"].empty());
  std::printf("Foxglove client during the run (viewer: %d poses, %d keyframes, %d voxels):\n",
              poses, keyframes, voxels);
  for (const std::string& topic : kTopics) {
    const json& c = seen["channels"][topic];
    std::printf("  %-22s %-26s %6d messages\n", topic.c_str(), c.value("schemaName", "?").c_str(),
                c.value("messages", 0));
    EXPECT_GT(c.value("messages", 0), 0) << topic;
  }
  EXPECT_EQ(seen["channels"]["/tf"]["schemaName"], "foxglove.FrameTransform");
  EXPECT_EQ(seen["transform"]["count"], poses);
  expect_same_pose(seen["transform"]["last"], v["last_pose"]);
  EXPECT_EQ(seen["transform"]["parent"], v["frame"]);
  EXPECT_EQ(seen["transform"]["child"], "camera");
  EXPECT_EQ(seen["trajectory"]["lastPoses"], poses);
  EXPECT_EQ(seen["clouds"]["distinct"], keyframes);
  EXPECT_GE(seen["clouds"]["count"].get<int>(), keyframes);  // plus re-sends where the graph moved
  EXPECT_EQ(seen["clouds"]["badStride"], 0);
  EXPECT_GT(seen["clouds"]["points"].get<int>(), 1000);
  EXPECT_EQ(seen["voxels"]["lastPoints"], voxels);
  EXPECT_EQ(seen["images"]["count"], keyframes);  // every keyframe's JPEG, as it came
  EXPECT_EQ(seen["images"]["jpeg"], keyframes);
  EXPECT_EQ(seen["status"]["processes"].size(), 3u) << seen["status"].dump();

  // A client that joins after the run gets the state when it subscribes.
  auto late = client("late", port, {"--exit-when-quiet-ms", "3000"});
  ASSERT_EQ(late->wait(60s), 0) << "the late client's exit\n" << late->output();
  const json l = read_seen("late");
  SCOPED_TRACE("late client: " + l.dump().substr(0, 3000));
  EXPECT_TRUE(l["schemaErrors"].empty());
  EXPECT_TRUE(l["decodeErrors"].empty());
  EXPECT_EQ(l["transform"]["count"], 1);  // the latest transform
  expect_same_pose(l["transform"]["last"], v["last_pose"]);
  EXPECT_EQ(l["trajectory"]["lastPoses"], poses);
  EXPECT_EQ(l["clouds"]["count"], keyframes);
  EXPECT_EQ(l["clouds"]["distinct"], keyframes);
  EXPECT_EQ(l["clouds"]["points"], seen["clouds"]["points"]);
  EXPECT_EQ(l["voxels"]["count"], 1);
  EXPECT_EQ(l["voxels"]["lastPoints"], voxels);
  EXPECT_EQ(l["images"]["count"], 1);  // the latest keyframe's image
  EXPECT_EQ(l["status"]["processes"], seen["status"]["processes"]);
  std::printf(
      "late client: %d transform, %d trajectory, %d clouds, %d voxel clouds (%d voxels), "
      "%d image, %d status\n",
      l["transform"]["count"].get<int>(), l["trajectory"]["count"].get<int>(),
      l["clouds"]["count"].get<int>(), l["voxels"]["count"].get<int>(),
      l["voxels"]["lastPoints"].get<int>(), l["images"]["count"].get<int>(),
      l["status"]["count"].get<int>());

  // The path is a WebSocket endpoint, not a page.
  EXPECT_EQ(test::http_get(port, "/foxglove").status, 404);

  live->signal(SIGTERM);
  EXPECT_EQ(live->wait(20s), 0) << live->output();
  mapper.signal(SIGTERM);
  EXPECT_EQ(mapper.wait(60s), 0) << mapper.output();
  viewer.signal(SIGTERM);
  EXPECT_EQ(viewer.wait(20s), 0) << viewer.output();
  EXPECT_NE(viewer.output().find("foxglove: 2 clients, 0 dropped"), std::string::npos)
      << viewer.output();
}

}  // namespace
}  // namespace rgbd

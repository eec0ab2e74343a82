// The Foxglove endpoint on real sockets: the web server hands it /foxglove,
// clients must offer foxglove.websocket.v1, get serverInfo and advertise,
// subscribe, and a client that reads nothing is dropped to the latest state
// while another one gets every message.
#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "clients/viewer/foxglove_server.hpp"
#include "clients/viewer/web_server.hpp"
#include "clients/viewer/ws_upgrade.hpp"
#include "foxglove/PointCloud.pb.h"
#include "tests/web_client.hpp"

namespace rgbd::viewer {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;
using test::WebSocketClient;

constexpr const char* kSubprotocol = "foxglove.websocket.v1";

void write_file(const fs::path& path, const std::string& content) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << content;
}

// A keyframe cloud of the page's protocol (kind 1) whose first point's x is
// its id, `points` points.
WireMessagePtr cloud(uint64_t seq, int64_t id, uint32_t points) {
  std::string b;
  auto put = [&](const auto& v) { b.append(reinterpret_cast<const char*>(&v), sizeof v); };
  put(uint32_t{1});
  put(points);
  put(static_cast<double>(id));
  const float pose[7] = {0, 0, 0, 0, 0, 0, 1};
  for (float f : pose) put(f);
  for (uint32_t i = 0; i < points; ++i) {
    put(i == 0 ? static_cast<float>(id) : 0.5f);
    put(0.0f);
    put(1.0f);
  }
  b.append(3 * size_t{points}, '\x7f');
  auto m = std::make_shared<WireMessage>();
  m->seq = seq;
  m->binary = true;
  m->bytes = std::move(b);
  return m;
}

// The id of a Message Data frame's cloud (its first point's x), or -1.
int64_t cloud_id(const WebSocketClient::Message& m) {
  if (!m.binary || m.bytes.size() < 13 || m.bytes[0] != 1) return -1;
  ::foxglove::PointCloud pc;
  if (!pc.ParseFromString(m.bytes.substr(13)) || pc.data().size() < 4) return -1;
  float x;
  std::memcpy(&x, pc.data().data(), 4);
  return static_cast<int64_t>(x);
}

class FoxgloveServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("rgbd_fox_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    write_file(root_ / "index.html", "<html>viewer</html>");
    write_file(root_ / "viewer.js", "export const x = 1;");
    write_file(root_ / "node_modules/three/build/three.module.js", "// three");
  }
  void TearDown() override {
    server_.reset();
    fox_.reset();
    fs::remove_all(root_);
  }

  void start(size_t max_queue_bytes) {
    FoxgloveOptions fox;
    fox.max_queue_bytes = max_queue_bytes;
    fox_ = std::make_unique<FoxgloveServer>(fox, [this](std::function<void()> work) {
      if (auto* s = web_.load()) s->post(std::move(work));
    });
    WebServerOptions options;
    options.port = 0;
    options.web_root = root_.string();
    options.three_root = (root_ / "node_modules/three").string();
    WebServer::Handlers handlers;
    handlers.snapshot = [](uint64_t) { return Snapshot{}; };
    handlers.upgrade_path = "/foxglove";
    handlers.upgrade = [this](WsUpgrade&& u) { fox_->accept(std::move(u)); };
    auto server = WebServer::start(options, std::move(handlers));
    ASSERT_TRUE(server.ok()) << server.error();
    server_ = std::move(server.value());
    web_ = server_.get();
  }

  // Connects, reads serverInfo and advertise, subscribes to the clouds.
  void join(WebSocketClient& c) {
    ASSERT_TRUE(c.connect(server_->port(), "/foxglove", kSubprotocol));
    auto info = c.read(5s);
    ASSERT_TRUE(info && !info->binary);
    EXPECT_EQ(json::parse(info->bytes)["op"], "serverInfo");
    auto advertise = c.read(5s);
    ASSERT_TRUE(advertise && !advertise->binary);
    const json a = json::parse(advertise->bytes);
    EXPECT_EQ(a["op"], "advertise");
    EXPECT_EQ(a["channels"].size(), foxglove::kChannelCount);
    ASSERT_TRUE(c.send_text(
        json{{"op", "subscribe"}, {"subscriptions", {{{"id", 7}, {"channelId", foxglove::kCloud}}}}}
            .dump()));
  }

  fs::path root_;
  std::unique_ptr<FoxgloveServer> fox_;
  std::unique_ptr<WebServer> server_;
  std::atomic<WebServer*> web_{nullptr};
};

TEST_F(FoxgloveServerTest, RefusesClientsWithoutTheSubprotocol) {
  start(16u << 20);
  WebSocketClient plain;
  EXPECT_FALSE(plain.connect(server_->port(), "/foxglove"));
  WebSocketClient fox;
  EXPECT_TRUE(fox.connect(server_->port(), "/foxglove", kSubprotocol));
  EXPECT_GE(fox_->counters().refused, 1u);
}

TEST_F(FoxgloveServerTest, ASlowClientIsDroppedToTheLatestStateAndOthersGetEverything) {
  start(1u << 20);
  WebSocketClient slow, fast;
  join(slow);
  join(fast);
  std::this_thread::sleep_for(200ms);  // the subscriptions arrive
  // 300 clouds of ~64 kB (19 MB) while `slow` reads nothing: beyond the
  // socket buffers and its 1 MB queue.
  constexpr int kClouds = 300;
  std::thread reader([&] {
    std::set<int64_t> ids;
    while (static_cast<int>(ids.size()) < kClouds) {
      auto m = fast.read(10s);
      if (!m) break;
      if (const int64_t id = cloud_id(*m); id >= 0) ids.insert(id);
    }
    EXPECT_EQ(static_cast<int>(ids.size()), kClouds);
  });
  for (int i = 0; i < kClouds; ++i) {
    fox_->publish(cloud(static_cast<uint64_t>(i + 1), i, 4000));
    std::this_thread::sleep_for(1ms);
  }
  reader.join();
  EXPECT_GE(fox_->counters().drops, 1u);
  // The slow client now reads: the state it was dropped to and what came
  // after hold every keyframe's cloud.
  std::set<int64_t> ids;
  while (auto m = slow.read(2s)) {
    if (const int64_t id = cloud_id(*m); id >= 0) ids.insert(id);
  }
  EXPECT_EQ(static_cast<int>(ids.size()), kClouds);
  EXPECT_EQ(fox_->counters().sessions_open, 2u);
}

}  // namespace
}  // namespace rgbd::viewer

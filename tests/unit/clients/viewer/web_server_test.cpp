#include <atomic>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "clients/viewer/web_server.hpp"
#include "tests/web_client.hpp"

namespace rgbd::viewer {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using nlohmann::json;
using test::WebSocketClient;

void write_file(const fs::path& path, const std::string& content) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << content;
}

WireMessagePtr text(uint64_t seq, const std::string& body) {
  auto m = std::make_shared<WireMessage>();
  m->seq = seq;
  m->bytes = body;
  return m;
}

// A web root of its own (no npm needed) and a snapshot handler that tells
// which live seq it contains.
class WebServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("rgbd_web_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    write_file(root_ / "index.html", "<html>viewer</html>");
    write_file(root_ / "viewer.js", "export const x = 1;");
    write_file(root_ / "style.css", "body{}");
    write_file(root_ / "node_modules/three/build/three.module.js", "// three");
    write_file(root_ / "node_modules/three/examples/jsm/controls/OrbitControls.js", "// orbit");
    write_file(root_ / "secret.txt", "no");
  }
  void TearDown() override {
    server_.reset();
    fs::remove_all(root_);
  }

  void start(size_t max_queue_bytes = 16u << 20) {
    WebServerOptions options;
    options.port = 0;
    options.web_root = root_.string();
    options.three_root = (root_ / "node_modules/three").string();
    options.max_queue_bytes = max_queue_bytes;
    WebServer::Handlers handlers;
    handlers.snapshot = [this](uint64_t session) {
      Snapshot s;
      s.messages.push_back(text(0, json{{"type", "hello"}, {"session", session}}.dump()));
      s.messages.push_back(text(0, json{{"type", "snapshot_end"}}.dump()));
      s.last_seq = snapshot_seq_;
      ++snapshots_;
      return s;
    };
    handlers.state_json = [] { return std::string(R"({"type":"counters","poses":7})"); };
    auto server = WebServer::start(options, std::move(handlers));
    ASSERT_TRUE(server.ok()) << server.error();
    server_ = std::move(server.value());
    ASSERT_NE(server_->port(), 0);
  }

  // Reads until `stop` holds for a text message's type, returning the types seen.
  std::vector<std::string> read_types(WebSocketClient& ws, size_t count) {
    std::vector<std::string> types;
    while (types.size() < count) {
      auto m = ws.read(5s);
      if (!m) break;
      types.push_back(m->binary ? "binary" : json::parse(m->bytes)["type"].get<std::string>());
    }
    return types;
  }

  fs::path root_;
  std::unique_ptr<WebServer> server_;
  std::atomic<uint64_t> snapshot_seq_{0};
  std::atomic<int> snapshots_{0};
};

TEST_F(WebServerTest, ServesThePageItsVendorFilesAndState) {
  start();
  const uint16_t port = server_->port();
  auto index = test::http_get(port, "/");
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.body, "<html>viewer</html>");
  EXPECT_EQ(index.content_type, "text/html; charset=utf-8");
  auto js = test::http_get(port, "/viewer.js?v=2");
  EXPECT_EQ(js.status, 200);
  EXPECT_EQ(js.content_type, "text/javascript; charset=utf-8");
  EXPECT_EQ(test::http_get(port, "/vendor/three/build/three.module.js").body, "// three");
  EXPECT_EQ(test::http_get(port, "/vendor/three/examples/jsm/controls/OrbitControls.js").status,
            200);
  auto state = test::http_get(port, "/api/state");
  EXPECT_EQ(state.status, 200);
  EXPECT_EQ(json::parse(state.body)["poses"], 7);
}

TEST_F(WebServerTest, RefusesPathsOutsideThePageAndOtherMethods) {
  start();
  const uint16_t port = server_->port();
  EXPECT_EQ(test::http_get(port, "/secret.txt").status, 404);  // only the page's own files
  EXPECT_EQ(test::http_get(port, "/vendor/three/../../secret.txt").status, 400);
  EXPECT_EQ(test::http_get(port, "/vendor/three/build/.hidden").status, 400);
  EXPECT_EQ(test::http_get(port, "/vendor/three/build/missing.js").status, 404);
  EXPECT_EQ(test::http_get(port, "/a%2e%2e/secret.txt").status, 400);
  EXPECT_EQ(test::http_request("127.0.0.1", port, "POST", "/api/state", "{}").status, 405);
  EXPECT_EQ(server_->counters().http_refused, 6u);
  // Still serving after the refusals.
  EXPECT_EQ(test::http_get(port, "/").status, 200);
}

TEST_F(WebServerTest, StartFailsClearlyWithoutThePageFiles) {
  WebServerOptions options;
  options.port = 0;
  options.web_root = (root_ / "nowhere").string();
  options.three_root = (root_ / "node_modules/three").string();
  auto server = WebServer::start(options, {});
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.error().find("index.html"), std::string::npos) << server.error();
}

TEST_F(WebServerTest, EveryBrowserGetsASnapshotThenTheLiveMessagesAfterIt) {
  start();
  WebSocketClient a;
  ASSERT_TRUE(a.connect(server_->port()));
  EXPECT_EQ(read_types(a, 2), (std::vector<std::string>{"hello", "snapshot_end"}));
  for (uint64_t seq = 1; seq <= 5; ++seq)
    server_->broadcast(text(seq, json{{"type", "pose"}, {"seq", seq}}.dump()));
  // b's snapshot claims to contain up to seq 5.
  snapshot_seq_ = 5;
  WebSocketClient b;
  ASSERT_TRUE(b.connect(server_->port()));
  EXPECT_EQ(read_types(b, 2), (std::vector<std::string>{"hello", "snapshot_end"}));
  for (uint64_t seq = 6; seq <= 8; ++seq)
    server_->broadcast(text(seq, json{{"type", "pose"}, {"seq", seq}}.dump()));
  std::vector<uint64_t> seen_a, seen_b;
  for (int i = 0; i < 8; ++i) {
    auto m = a.read(5s);
    ASSERT_TRUE(m) << "a message " << i << ", sent " << server_->counters().messages_sent;
    seen_a.push_back(json::parse(m->bytes)["seq"]);
  }
  for (int i = 0; i < 3; ++i) {
    auto m = b.read(5s);
    ASSERT_TRUE(m);
    seen_b.push_back(json::parse(m->bytes)["seq"]);
  }
  EXPECT_EQ(seen_a, (std::vector<uint64_t>{1, 2, 3, 4, 5, 6, 7, 8}));
  EXPECT_EQ(seen_b, (std::vector<uint64_t>{6, 7, 8}));
  EXPECT_EQ(server_->counters().sessions_open, 2u);
  a.close();
  b.close();
  for (int i = 0; i < 100 && server_->counters().sessions_open > 0; ++i)
    std::this_thread::sleep_for(20ms);
  EXPECT_EQ(server_->counters().sessions_open, 0u);
  EXPECT_EQ(server_->counters().sessions_total, 2u);
}

TEST_F(WebServerTest, ABrowserThatFallsBehindGetsAFreshSnapshotAndOthersAreNotHeldBack) {
  start(4u << 20);
  WebSocketClient slow, fast;
  ASSERT_TRUE(slow.connect(server_->port()));
  ASSERT_TRUE(fast.connect(server_->port()));
  EXPECT_EQ(read_types(slow, 2).size(), 2u);
  EXPECT_EQ(read_types(fast, 2).size(), 2u);
  // 300 messages of 64 kB (19.2 MB), beyond what the socket buffers and the
  // 4 MB queue hold while `slow` reads nothing; `fast` keeps up.
  const std::string pad(64 << 10, 'x');
  std::atomic<bool> done{false};
  std::thread reader([&] {
    int got = 0;
    while (got < 300) {
      auto m = fast.read(10s);
      if (!m) break;
      if (m->bytes.find(R"("type":"pose")") != std::string::npos) ++got;
    }
    EXPECT_EQ(got, 300);
    done = true;
  });
  for (uint64_t seq = 1; seq <= 300; ++seq) {
    snapshot_seq_ = seq;
    server_->broadcast(text(seq, json{{"type", "pose"}, {"seq", seq}, {"pad", pad}}.dump()));
    std::this_thread::sleep_for(1ms);
  }
  reader.join();
  EXPECT_TRUE(done);
  EXPECT_GE(server_->counters().resyncs, 1u);
  // The slow browser now reads: somewhere in its stream is a new hello, and
  // after it only messages newer than the snapshot it stands for.
  int hellos = 0;
  uint64_t last_seq = 0;
  bool ordered = true;
  while (auto m = slow.read(2s)) {
    const json j = json::parse(m->bytes);
    if (j["type"] == "hello") ++hellos;
    if (j["type"] == "pose") {
      const uint64_t seq = j["seq"];
      ordered &= seq > last_seq;
      last_seq = seq;
    }
  }
  EXPECT_GE(hellos, 1);
  EXPECT_TRUE(ordered);
}

}  // namespace
}  // namespace rgbd::viewer

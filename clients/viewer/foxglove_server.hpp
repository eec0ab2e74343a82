#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "clients/viewer/foxglove_channels.hpp"
#include "clients/viewer/viewer_model.hpp"

namespace rgbd::viewer {

struct WsUpgrade;  // ws_upgrade.hpp

struct FoxgloveOptions {
  std::string name = "slam_viewer";
  // A client whose unsent messages exceed this is dropped to the latest
  // state (its queue is discarded, the state of its channels sent instead).
  size_t max_queue_bytes = 16u << 20;
  double flush_period_s = 0.5;  // trajectory and voxel messages, at most this often
  foxglove::ChannelOptions channels;
};

struct FoxgloveCounters {
  uint64_t sessions_open = 0;
  uint64_t sessions_total = 0;
  uint64_t drops = 0;  // clients dropped to the latest state
  uint64_t bytes_sent = 0;
  uint64_t refused = 0;  // client requests refused (bad JSON, unknown channel, ...)
  std::array<uint64_t, foxglove::kChannelCount + 1> sent{};  // messages, by channel id
};

// The Foxglove WebSocket protocol (foxglove.websocket.v1) next to the page:
// the web server hands it the upgrades of its path, and it runs on the web
// server's I/O thread (`post`). Fed with the model's live messages and the
// keyframes' images; every client has its own queue, so a slow one is
// dropped to the latest state and never holds the viewer back.
class FoxgloveServer {
 public:
  using Post = std::function<void(std::function<void()>)>;

  FoxgloveServer(const FoxgloveOptions& options, Post post);
  ~FoxgloveServer();
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  // Any thread; in the model's order (its sink holds the lock).
  void publish(const WireMessagePtr& message);
  // A keyframe's JPEG as it came. Any thread.
  void publish_image(int64_t stamp_ns, const std::vector<uint8_t>& jpeg);
  // Sends the coalesced channels when due. Any thread, periodically.
  void tick();
  // A new client (I/O thread).
  void accept(WsUpgrade&& upgrade);

  FoxgloveCounters counters() const;

  struct State;

 private:
  std::shared_ptr<State> state_;
  Post post_;
};

}  // namespace rgbd::viewer

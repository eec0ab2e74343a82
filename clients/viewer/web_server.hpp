#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "clients/viewer/viewer_model.hpp"
#include "common/result.hpp"

namespace rgbd::viewer {

namespace detail {
struct WebServerState;  // web_server.cpp
}
struct WsUpgrade;  // ws_upgrade.hpp

struct WebServerOptions {
  std::string bind_address = "127.0.0.1";
  uint16_t port = 8080;    // 0: any free port (port() tells which)
  std::string web_root;    // index.html, viewer.js, style.css
  std::string three_root;  // the npm package `three` (web/node_modules/three)
  // A session whose unsent live messages exceed this is sent a fresh
  // snapshot instead (PROTOCOL.md): a slow browser costs memory, never stalls.
  size_t max_queue_bytes = 16u << 20;
};

struct WebServerCounters {
  uint64_t sessions_open = 0;
  uint64_t sessions_total = 0;
  uint64_t resyncs = 0;
  uint64_t messages_sent = 0;
  uint64_t bytes_sent = 0;
  uint64_t http_requests = 0;
  uint64_t http_refused = 0;  // 400 / 404 / 405
};

// HTTP (the page and its files, /api/state) and WebSocket (/ws) on one port,
// served by one I/O thread of its own (Boost.Beast). Every browser session
// has its own send queue: broadcast() never waits for a socket.
class WebServer {
 public:
  struct Handlers {
    std::function<Snapshot(uint64_t session)> snapshot;  // called on the I/O thread
    std::function<std::string()> state_json;             // body of /api/state
    // WebSocket upgrades of `upgrade_path` (the Foxglove endpoint) go to
    // `upgrade`, called on the I/O thread, which takes the connection.
    std::string upgrade_path;
    std::function<void(WsUpgrade&&)> upgrade;
  };

  // Binds and starts serving; the reason on failure (port in use, missing
  // files of the page).
  static Result<std::unique_ptr<WebServer>> start(const WebServerOptions& options,
                                                  Handlers handlers);
  ~WebServer();  // stops: closes every session, joins the I/O thread
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  // Queues a live message for every open session. Any thread; calls must
  // come in seq order (the model's sink holds its lock).
  void broadcast(const WireMessagePtr& message);
  // Runs `work` on the I/O thread (never inside the call). Any thread.
  void post(std::function<void()> work);

  uint16_t port() const;
  WebServerCounters counters() const;

 private:
  WebServer();
  std::unique_ptr<detail::WebServerState> impl_;
};

}  // namespace rgbd::viewer

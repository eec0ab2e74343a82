#include "clients/viewer/web_server.hpp"

#include <atomic>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <utility>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "clients/viewer/ws_upgrade.hpp"
#include "common/logging.hpp"

namespace rgbd::viewer {

namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
namespace fs = std::filesystem;
using tcp = net::ip::tcp;
using error_code = boost::system::error_code;

constexpr const char* kServerName = "rgbd-slam_viewer";

const char* content_type(const fs::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  return "application/octet-stream";
}

// Only plain relative names reach the file system: no "..", no hidden files,
// nothing outside [A-Za-z0-9_./-].
bool safe_relative_path(const std::string& path) {
  if (path.empty() || path.front() == '/') return false;
  for (char c : path) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '.' || c == '/' || c == '-';
    if (!ok) return false;
  }
  std::stringstream parts(path);
  for (std::string part; std::getline(parts, part, '/');)
    if (part.empty() || part.front() == '.') return false;
  return true;
}

std::optional<std::string> read_file(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream content;
  content << in.rdbuf();
  return content.str();
}

}  // namespace

class WsSession;

namespace detail {

struct WebServerState {
  WebServerOptions options;
  WebServer::Handlers handlers;
  std::shared_ptr<spdlog::logger> log = get_logger("viewer.web");

  std::atomic<uint64_t> sessions_open{0}, sessions_total{0}, resyncs{0}, messages_sent{0},
      bytes_sent{0}, http_requests{0}, http_refused{0};
  uint16_t bound_port = 0;

  // Live messages broadcast() queued for the I/O thread, in seq order; one
  // post wakes it for all of them (a batch of the node is one wake-up).
  std::mutex pending_mutex;
  std::vector<WireMessagePtr> pending;

  // I/O thread only.
  std::vector<std::weak_ptr<WsSession>> sessions;
  uint64_t next_session = 1;

  // Destroyed explicitly in stop(), acceptor first: pending handlers (and
  // the sessions they keep alive) go with the io_context while the rest of
  // state still exists.
  std::unique_ptr<net::io_context> io;
  std::unique_ptr<tcp::acceptor> acceptor;
  std::thread thread;

  void accept();
  void deliver(const WireMessagePtr& message);
  http::response<http::string_body> respond(const http::request<http::string_body>& request);
  void stop();
};

}  // namespace detail

using detail::WebServerState;

// One browser's WebSocket. The page never sends data; reads only process
// control frames (close, ping) and notice a dead peer.
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, WebServerState& server, uint64_t id)
      : ws_(std::move(socket)), server_(server), id_(id) {}

  void start(http::request<http::string_body> request) {
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, kServerName); }));
    ws_.async_accept(request, [self = shared_from_this()](error_code ec) { self->on_accept(ec); });
  }

  void deliver(const WireMessagePtr& message) {
    if (!open_ || message->seq <= skip_through_) return;
    // An empty queue takes any message, however large, so one big cloud can
    // never resync a session forever.
    if (live_bytes_ > 0 && live_bytes_ + message->bytes.size() > server_.options.max_queue_bytes) {
      resync();
      return;
    }
    queue_.push_back({message, true});
    live_bytes_ += message->bytes.size();
    write_next();
  }

 private:
  struct Queued {
    WireMessagePtr message;
    bool live;  // counted in live_bytes_ (snapshot messages are not)
  };

  void on_accept(error_code ec) {
    if (ec) {
      server_.log->debug("session {}: handshake failed: {}", id_, ec.message());
      return;
    }
    open_ = true;
    ++server_.sessions_open;
    ++server_.sessions_total;
    server_.sessions.push_back(weak_from_this());
    server_.log->info("browser session {} opened ({} open)", id_, server_.sessions_open.load());
    send_snapshot();
    read_next();
  }

  void send_snapshot() {
    Snapshot snapshot = server_.handlers.snapshot(id_);
    skip_through_ = snapshot.last_seq;
    for (auto& m : snapshot.messages) queue_.push_back({std::move(m), false});
    write_next();
  }

  // Drops the unsent messages (not the one being written) and sends the
  // current state instead.
  void resync() {
    const size_t keep = writing_ ? 1 : 0;
    while (queue_.size() > keep) queue_.pop_back();
    live_bytes_ = keep && queue_.front().live ? queue_.front().message->bytes.size() : 0;
    ++server_.resyncs;
    server_.log->warn("browser session {} fell behind: sending a fresh snapshot", id_);
    send_snapshot();
  }

  void read_next() {
    ws_.async_read(in_, [self = shared_from_this()](error_code ec, size_t n) {
      if (ec) return self->close(ec);
      self->in_.consume(n);
      self->read_next();
    });
  }

  void write_next() {
    if (writing_ || queue_.empty() || !open_) return;
    writing_ = true;
    const WireMessagePtr& m = queue_.front().message;
    ws_.binary(m->binary);
    ws_.async_write(net::buffer(m->bytes), [self = shared_from_this()](error_code ec, size_t n) {
      self->on_write(ec, n);
    });
  }

  void on_write(error_code ec, size_t n) {
    writing_ = false;
    if (ec) return close(ec);
    if (queue_.front().live) live_bytes_ -= queue_.front().message->bytes.size();
    queue_.pop_front();
    ++server_.messages_sent;
    server_.bytes_sent += n;
    write_next();
  }

  void close(error_code ec) {
    if (!open_) return;
    open_ = false;
    queue_.clear();
    --server_.sessions_open;
    server_.log->info("browser session {} closed ({}; {} open)", id_,
                      ec == websocket::error::closed ? "by the browser" : ec.message(),
                      server_.sessions_open.load());
  }

  websocket::stream<beast::tcp_stream> ws_;
  WebServerState& server_;
  const uint64_t id_;
  beast::flat_buffer in_;
  std::deque<Queued> queue_;
  size_t live_bytes_ = 0;
  bool writing_ = false;
  bool open_ = false;
  uint64_t skip_through_ = 0;
};

// One HTTP connection (keep-alive); hands itself over to a WsSession on an
// upgrade of /ws.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, WebServerState& server)
      : stream_(std::move(socket)), server_(server) {}

  void read_next() {
    request_ = {};
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, request_,
                     [self = shared_from_this()](error_code ec, size_t) { self->on_read(ec); });
  }

 private:
  void on_read(error_code ec) {
    if (ec == http::error::end_of_stream) {
      stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
      return;
    }
    if (ec) return;
    ++server_.http_requests;
    if (websocket::is_upgrade(request_) && request_.target() == "/ws") {
      auto session =
          std::make_shared<WsSession>(stream_.release_socket(), server_, server_.next_session++);
      session->start(std::move(request_));
      return;
    }
    if (websocket::is_upgrade(request_) && server_.handlers.upgrade &&
        request_.target().substr(0, request_.target().find('?')) == server_.handlers.upgrade_path) {
      server_.handlers.upgrade(WsUpgrade{stream_.release_socket(), std::move(request_)});
      return;
    }
    auto response = std::make_shared<http::response<http::string_body>>(server_.respond(request_));
    http::async_write(stream_, *response,
                      [self = shared_from_this(), response](error_code write_ec, size_t) {
                        if (write_ec) return;
                        if (response->need_eof()) {
                          error_code ignored;
                          self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
                          return;
                        }
                        self->read_next();
                      });
  }

  beast::tcp_stream stream_;
  WebServerState& server_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> request_;
};

void WebServerState::accept() {
  acceptor->async_accept([this](error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec != net::error::operation_aborted) log->warn("accept: {}", ec.message());
      if (!acceptor->is_open()) return;
    } else {
      std::make_shared<HttpSession>(std::move(socket), *this)->read_next();
    }
    accept();
  });
}

void WebServerState::deliver(const WireMessagePtr& message) {
  // Closed sessions drop out of the list here (a self-move would empty a weak_ptr).
  size_t alive = 0;
  for (size_t i = 0; i < sessions.size(); ++i) {
    if (auto session = sessions[i].lock()) {
      session->deliver(message);
      if (alive != i) sessions[alive] = std::move(sessions[i]);
      ++alive;
    }
  }
  sessions.resize(alive);
}

http::response<http::string_body> WebServerState::respond(
    const http::request<http::string_body>& request) {
  auto reply = [&](http::status status, std::string body, const char* type) {
    http::response<http::string_body> res{status, request.version()};
    res.set(http::field::server, kServerName);
    res.set(http::field::content_type, type);
    res.set(http::field::cache_control, "no-cache");
    res.keep_alive(request.keep_alive());
    res.body() = std::move(body);
    res.prepare_payload();
    if (status != http::status::ok) ++http_refused;
    return res;
  };
  if (request.method() != http::verb::get && request.method() != http::verb::head)
    return reply(http::status::method_not_allowed, "GET only\n", "text/plain");
  std::string target(request.target());
  if (const size_t q = target.find('?'); q != std::string::npos) target.resize(q);
  if (target == "/api/state")
    return reply(http::status::ok, handlers.state_json ? handlers.state_json() : "{}",
                 "application/json");
  if (target == "/") target = "/index.html";

  fs::path file;
  const std::string vendor = "/vendor/three/";
  if (target.rfind(vendor, 0) == 0) {
    const std::string rest = target.substr(vendor.size());
    if (!safe_relative_path(rest))
      return reply(http::status::bad_request, "bad path\n", "text/plain");
    file = fs::path(options.three_root) / rest;
  } else if (target == "/index.html" || target == "/viewer.js" || target == "/style.css") {
    file = fs::path(options.web_root) / target.substr(1);
  } else {
    if (!safe_relative_path(target.substr(1)))
      return reply(http::status::bad_request, "bad path\n", "text/plain");
    return reply(http::status::not_found, "not found\n", "text/plain");
  }
  auto body = read_file(file);
  if (!body) return reply(http::status::not_found, "not found\n", "text/plain");
  auto res = reply(http::status::ok, std::move(*body), content_type(file));
  if (request.method() == http::verb::head) res.body().clear();
  return res;
}

void WebServerState::stop() {
  if (!io) return;
  io->stop();
  if (thread.joinable()) thread.join();
  sessions.clear();
  acceptor.reset();
  io.reset();
}

WebServer::WebServer() : impl_(std::make_unique<WebServerState>()) {}

WebServer::~WebServer() {
  impl_->stop();
}

Result<std::unique_ptr<WebServer>> WebServer::start(const WebServerOptions& options,
                                                    Handlers handlers) {
  using R = Result<std::unique_ptr<WebServer>>;
  for (const fs::path& required :
       {fs::path(options.web_root) / "index.html", fs::path(options.web_root) / "viewer.js",
        fs::path(options.three_root) / "build" / "three.module.js"}) {
    std::error_code ec;
    if (!fs::is_regular_file(required, ec))
      return R::failure("the page's file " + required.string() +
                        " is missing (web files come from clients/viewer/web; three.js from "
                        "`npm ci` there, which deploy/install_deps.sh runs)");
  }
  std::unique_ptr<WebServer> server(new WebServer());
  WebServerState& s = *server->impl_;
  s.options = options;
  s.handlers = std::move(handlers);
  s.io = std::make_unique<net::io_context>(1);
  s.acceptor = std::make_unique<tcp::acceptor>(*s.io);
  error_code ec;
  const auto address = net::ip::make_address(options.bind_address, ec);
  if (ec) return R::failure("bad bind address '" + options.bind_address + "': " + ec.message());
  const tcp::endpoint endpoint(address, options.port);
  s.acceptor->open(endpoint.protocol(), ec);
  if (!ec) s.acceptor->set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) s.acceptor->bind(endpoint, ec);
  if (!ec) s.acceptor->listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    return R::failure("cannot listen on " + options.bind_address + ":" +
                      std::to_string(options.port) + ": " + ec.message());
  s.bound_port = s.acceptor->local_endpoint().port();
  s.accept();
  s.thread = std::thread([&s] { s.io->run(); });
  return R(std::move(server));
}

void WebServer::broadcast(const WireMessagePtr& message) {
  WebServerState* impl = impl_.get();
  {
    std::lock_guard<std::mutex> lock(impl->pending_mutex);
    impl->pending.push_back(message);
    if (impl->pending.size() > 1) return;  // a post is on its way and takes this one too
  }
  net::post(*impl->io, [impl] {
    std::vector<WireMessagePtr> batch;
    {
      std::lock_guard<std::mutex> lock(impl->pending_mutex);
      batch.swap(impl->pending);
    }
    for (const WireMessagePtr& m : batch) impl->deliver(m);
  });
}

void WebServer::post(std::function<void()> work) {
  net::post(*impl_->io, std::move(work));
}

uint16_t WebServer::port() const {
  return impl_->bound_port;
}

WebServerCounters WebServer::counters() const {
  const WebServerState& s = *impl_;
  WebServerCounters c;
  c.sessions_open = s.sessions_open;
  c.sessions_total = s.sessions_total;
  c.resyncs = s.resyncs;
  c.messages_sent = s.messages_sent;
  c.bytes_sent = s.bytes_sent;
  c.http_requests = s.http_requests;
  c.http_refused = s.http_refused;
  return c;
}

}  // namespace rgbd::viewer

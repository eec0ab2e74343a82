#include "clients/viewer/foxglove_server.hpp"

#include <atomic>
#include <chrono>
#include <deque>
#include <map>
#include <utility>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "clients/viewer/ws_upgrade.hpp"
#include "common/logging.hpp"

namespace rgbd::viewer {

namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using error_code = boost::system::error_code;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr const char* kSubprotocol = "foxglove.websocket.v1";
constexpr uint8_t kOpMessageData = 0x01;

// True if the comma-separated Sec-WebSocket-Protocol list offers `wanted`.
bool offers(beast::string_view list, const std::string& wanted) {
  size_t begin = 0;
  while (begin <= list.size()) {
    size_t end = list.find(',', begin);
    if (end == beast::string_view::npos) end = list.size();
    beast::string_view item = list.substr(begin, end - begin);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
    if (item == wanted) return true;
    begin = end + 1;
  }
  return false;
}

std::string advertise_json() {
  json channels = json::array();
  for (const foxglove::ChannelInfo& c : foxglove::channels()) {
    channels.push_back({{"id", c.id},
                        {"topic", c.topic},
                        {"encoding", c.encoding},
                        {"schemaName", c.schema_name},
                        {"schema", c.schema},
                        {"schemaEncoding", c.schema_encoding}});
  }
  return json{{"op", "advertise"}, {"channels", channels}}.dump();
}

}  // namespace

class FoxSession;

struct FoxgloveServer::State {
  FoxgloveOptions options;
  std::shared_ptr<spdlog::logger> log = get_logger("viewer.foxglove");
  foxglove::ChannelState channels;
  std::string session_id;
  Clock::time_point last_flush{};

  // I/O thread only.
  std::vector<std::weak_ptr<FoxSession>> sessions;
  uint64_t next_session = 1;
  std::vector<foxglove::Outgoing> out;  // reused

  std::atomic<uint64_t> sessions_open{0}, sessions_total{0}, drops{0}, bytes_sent{0}, refused{0};
  std::array<std::atomic<uint64_t>, foxglove::kChannelCount + 1> sent{};

  explicit State(const FoxgloveOptions& o) : options(o), channels(o.channels) {}

  uint32_t wanted() const;
  void deliver(const std::vector<foxglove::Outgoing>& messages);
};

// One Foxglove client: subscriptions by channel, a send queue of its own.
class FoxSession : public std::enable_shared_from_this<FoxSession> {
 public:
  FoxSession(tcp::socket&& socket, std::shared_ptr<FoxgloveServer::State> server, uint64_t id)
      : ws_(std::move(socket)), server_(std::move(server)), id_(id) {}

  void start(http::request<http::string_body> request) {
    if (!offers(request[http::field::sec_websocket_protocol], kSubprotocol)) {
      ++server_->refused;
      auto res = std::make_shared<http::response<http::string_body>>(http::status::bad_request,
                                                                     request.version());
      res->set(http::field::content_type, "text/plain");
      res->body() = std::string(
                        "this endpoint speaks the Foxglove WebSocket protocol: the client "
                        "must offer the subprotocol ") +
                    kSubprotocol + "\n";
      res->prepare_payload();
      res->keep_alive(false);
      http::async_write(
          ws_.next_layer(), *res, [self = shared_from_this(), res](error_code, size_t) {
            error_code ignored;
            self->ws_.next_layer().socket().shutdown(tcp::socket::shutdown_both, ignored);
          });
      return;
    }
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(http::field::server, "rgbd-slam_viewer");
      res.set(http::field::sec_websocket_protocol, kSubprotocol);
    }));
    ws_.async_accept(request, [self = shared_from_this()](error_code ec) { self->on_accept(ec); });
  }

  bool open() const { return open_; }
  uint32_t wanted() const { return wanted_; }

  // A live message of a channel; sent if the client subscribes to it.
  void deliver(const foxglove::Outgoing& m) {
    if (!open_) return;
    auto sub = by_channel_.find(m.channel);
    if (sub == by_channel_.end()) return;
    if (live_bytes_ > 0 && live_bytes_ + m.payload->size() > server_->options.max_queue_bytes) {
      drop_to_state();
      return;
    }
    enqueue_data(sub->second, m, true);
    write_next();
  }

 private:
  struct Queued {
    std::string head;  // a text message, or the binary Message Data header
    std::shared_ptr<const std::string> payload;  // null for a text message
    uint32_t channel = 0;
    bool live = false;  // counted in live_bytes_
  };

  void enqueue_data(uint32_t subscription, const foxglove::Outgoing& m, bool live) {
    Queued q;
    q.head.resize(13);
    q.head[0] = static_cast<char>(kOpMessageData);
    std::memcpy(&q.head[1], &subscription, 4);  // little-endian, as every target here
    std::memcpy(&q.head[5], &m.log_time_ns, 8);
    q.payload = m.payload;
    q.channel = m.channel;
    q.live = live;
    if (live) live_bytes_ += m.payload->size();
    queue_.push_back(std::move(q));
  }

  void send_text(std::string text) {
    Queued q;
    q.head = std::move(text);
    queue_.push_back(std::move(q));
    write_next();
  }

  void status(int level, const std::string& message) {
    send_text(json{{"op", "status"}, {"level", level}, {"message", message}}.dump());
  }

  void on_accept(error_code ec) {
    if (ec) {
      server_->log->debug("client {}: handshake failed: {}", id_, ec.message());
      return;
    }
    open_ = true;
    ++server_->sessions_open;
    ++server_->sessions_total;
    server_->sessions.push_back(weak_from_this());
    server_->log->info("Foxglove client {} connected ({} open)", id_,
                       server_->sessions_open.load());
    send_text(json{{"op", "serverInfo"},
                   {"name", server_->options.name},
                   {"capabilities", json::array()},
                   {"metadata", {{"viewer", server_->options.name}}},
                   {"sessionId", server_->session_id}}
                  .dump());
    send_text(advertise_json());
    read_next();
  }

  // The state of one channel, outside the live budget (as the page's snapshot).
  void send_state(uint32_t channel, uint32_t subscription) {
    std::vector<foxglove::Outgoing> state;
    server_->channels.state(channel, state);
    for (const foxglove::Outgoing& m : state) enqueue_data(subscription, m, false);
    write_next();
  }

  void drop_to_state() {
    std::deque<Queued> kept;
    for (size_t i = 0; i < queue_.size(); ++i) {
      // The message being written, and every text message, stay.
      if ((i == 0 && writing_) || !queue_[i].payload) kept.push_back(std::move(queue_[i]));
    }
    queue_ = std::move(kept);
    live_bytes_ = 0;
    if (writing_ && queue_.front().live) live_bytes_ = queue_.front().payload->size();
    ++server_->drops;
    server_->log->warn("Foxglove client {} fell behind: dropped to the latest state", id_);
    for (const auto& [channel, subscription] : by_channel_) send_state(channel, subscription);
  }

  void on_text(const std::string& text) {
    json j = json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      ++server_->refused;
      return status(2, "not a JSON object");
    }
    const std::string op = j.value("op", "");
    if (op == "subscribe" && j.contains("subscriptions") && j["subscriptions"].is_array()) {
      for (const json& s : j["subscriptions"]) {
        if (!s.is_object() || !s.contains("id") || !s.contains("channelId") ||
            !s["id"].is_number_unsigned() || !s["channelId"].is_number_unsigned()) {
          ++server_->refused;
          status(2, "bad subscription: " + s.dump());
          continue;
        }
        const uint32_t id = s["id"].get<uint32_t>();
        const uint32_t channel = s["channelId"].get<uint32_t>();
        if (channel < 1 || channel > foxglove::kChannelCount) {
          ++server_->refused;
          status(2, "unknown channel " + std::to_string(channel));
          continue;
        }
        if (by_subscription_.count(id) || by_channel_.count(channel)) {
          ++server_->refused;
          status(1, "subscription " + std::to_string(id) + " or channel " +
                        std::to_string(channel) + " already subscribed");
          continue;
        }
        by_subscription_[id] = channel;
        by_channel_[channel] = id;
        wanted_ |= 1u << channel;
        send_state(channel, id);
      }
    } else if (op == "unsubscribe" && j.contains("subscriptionIds") &&
               j["subscriptionIds"].is_array()) {
      for (const json& s : j["subscriptionIds"]) {
        if (!s.is_number_unsigned()) continue;
        auto it = by_subscription_.find(s.get<uint32_t>());
        if (it == by_subscription_.end()) continue;
        by_channel_.erase(it->second);
        wanted_ &= ~(1u << it->second);
        by_subscription_.erase(it);
      }
    } else {
      ++server_->refused;
      status(1, "unsupported op '" + op + "' (this server only streams)");
    }
  }

  void read_next() {
    ws_.async_read(in_, [self = shared_from_this()](error_code ec, size_t n) {
      if (ec) return self->close(ec);
      if (self->ws_.got_text()) self->on_text(beast::buffers_to_string(self->in_.data()));
      self->in_.consume(n);
      self->read_next();
    });
  }

  void write_next() {
    if (writing_ || queue_.empty() || !open_) return;
    writing_ = true;
    const Queued& q = queue_.front();
    auto done = [self = shared_from_this()](error_code ec, size_t n) { self->on_write(ec, n); };
    if (!q.payload) {
      ws_.text(true);
      ws_.async_write(net::buffer(q.head), std::move(done));
    } else {
      ws_.binary(true);
      const std::array<net::const_buffer, 2> buffers{net::buffer(q.head), net::buffer(*q.payload)};
      ws_.async_write(buffers, std::move(done));
    }
  }

  void on_write(error_code ec, size_t n) {
    writing_ = false;
    if (ec) return close(ec);
    const Queued& q = queue_.front();
    if (q.live) live_bytes_ -= q.payload->size();
    if (q.payload) ++server_->sent[q.channel];
    server_->bytes_sent += n;
    queue_.pop_front();
    write_next();
  }

  void close(error_code ec) {
    if (!open_) return;
    open_ = false;
    queue_.clear();
    wanted_ = 0;
    --server_->sessions_open;
    server_->log->info("Foxglove client {} disconnected ({}; {} open)", id_,
                       ec == websocket::error::closed ? "by the client" : ec.message(),
                       server_->sessions_open.load());
  }

  websocket::stream<beast::tcp_stream> ws_;
  std::shared_ptr<FoxgloveServer::State> server_;
  const uint64_t id_;
  beast::flat_buffer in_;
  std::deque<Queued> queue_;
  size_t live_bytes_ = 0;
  bool writing_ = false;
  bool open_ = false;
  uint32_t wanted_ = 0;                           // a bit per subscribed channel id
  std::map<uint32_t, uint32_t> by_subscription_;  // subscription id -> channel
  std::map<uint32_t, uint32_t> by_channel_;       // channel -> subscription id
};

uint32_t FoxgloveServer::State::wanted() const {
  uint32_t w = 0;
  for (const auto& weak : sessions)
    if (auto s = weak.lock()) w |= s->wanted();
  return w;
}

void FoxgloveServer::State::deliver(const std::vector<foxglove::Outgoing>& messages) {
  if (messages.empty()) return;
  size_t alive = 0;
  for (size_t i = 0; i < sessions.size(); ++i) {
    if (auto session = sessions[i].lock(); session && session->open()) {
      for (const foxglove::Outgoing& m : messages) session->deliver(m);
      if (alive != i) sessions[alive] = std::move(sessions[i]);
      ++alive;
    }
  }
  sessions.resize(alive);
}

FoxgloveServer::FoxgloveServer(const FoxgloveOptions& options, Post post)
    : state_(std::make_shared<State>(options)), post_(std::move(post)) {
  state_->session_id = std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(
                                          std::chrono::system_clock::now().time_since_epoch())
                                          .count());
  (void)foxglove::channels();  // builds the schemas once, here rather than on the I/O thread
}

FoxgloveServer::~FoxgloveServer() = default;

void FoxgloveServer::publish(const WireMessagePtr& message) {
  post_([s = state_, message] {
    s->out.clear();
    s->channels.on_wire(message, s->wanted(), s->out);
    s->deliver(s->out);
  });
}

void FoxgloveServer::publish_image(int64_t stamp_ns, const std::vector<uint8_t>& jpeg) {
  auto bytes = std::make_shared<const std::string>(jpeg.begin(), jpeg.end());
  post_([s = state_, stamp_ns, bytes] {
    s->out.clear();
    s->channels.on_image(stamp_ns, bytes, s->wanted(), s->out);
    s->deliver(s->out);
  });
}

void FoxgloveServer::tick() {
  post_([s = state_] {
    const auto now = Clock::now();
    if (now - s->last_flush < std::chrono::duration<double>(s->options.flush_period_s)) return;
    s->last_flush = now;
    s->out.clear();
    s->channels.flush(s->wanted(), s->out);
    s->deliver(s->out);
  });
}

void FoxgloveServer::accept(WsUpgrade&& upgrade) {
  auto session =
      std::make_shared<FoxSession>(std::move(upgrade.socket), state_, state_->next_session++);
  session->start(std::move(upgrade.request));
}

FoxgloveCounters FoxgloveServer::counters() const {
  const State& s = *state_;
  FoxgloveCounters c;
  c.sessions_open = s.sessions_open;
  c.sessions_total = s.sessions_total;
  c.drops = s.drops;
  c.bytes_sent = s.bytes_sent;
  c.refused = s.refused;
  for (size_t i = 0; i < c.sent.size(); ++i) c.sent[i] = s.sent[i];
  return c;
}

}  // namespace rgbd::viewer

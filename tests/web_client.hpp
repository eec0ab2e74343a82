#pragma once

// Minimal blocking HTTP and WebSocket clients (Boost.Beast) for the viewer's
// tests: fetch a page, drive chromedriver's WebDriver API, read the
// viewer's WebSocket like a browser does.

#include <chrono>
#include <optional>
#include <string>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

namespace rgbd::test {

struct HttpReply {
  int status = 0;  // 0: no connection
  std::string body;
  std::string content_type;
};

inline HttpReply http_request(const std::string& host, uint16_t port, const std::string& method,
                              const std::string& target, const std::string& body = "",
                              std::chrono::seconds timeout = std::chrono::seconds(30)) {
  namespace beast = boost::beast;
  namespace http = beast::http;
  HttpReply reply;
  try {
    boost::asio::io_context io;
    beast::tcp_stream stream(io);
    stream.expires_after(timeout);
    boost::asio::ip::tcp::resolver resolver(io);
    stream.connect(resolver.resolve(host, std::to_string(port)));
    http::request<http::string_body> req{http::string_to_verb(method), target, 11};
    req.set(http::field::host, host);
    if (!body.empty()) {
      req.set(http::field::content_type, "application/json");
      req.body() = body;
    }
    req.prepare_payload();
    http::write(stream, req);
    beast::flat_buffer buffer;
    http::response<http::string_body> res;
    http::read(stream, buffer, res);
    reply.status = static_cast<int>(res.result_int());
    reply.body = res.body();
    reply.content_type = std::string(res[http::field::content_type]);
    beast::error_code ignored;
    stream.socket().shutdown(boost::asio::ip::tcp::socket::shutdown_both, ignored);
  } catch (const std::exception&) {
    reply.status = 0;
  }
  return reply;
}

inline HttpReply http_get(uint16_t port, const std::string& target) {
  return http_request("127.0.0.1", port, "GET", target);
}

// A WebSocket client that reads one message at a time, with a timeout.
class WebSocketClient {
 public:
  struct Message {
    bool binary = false;
    std::string bytes;
  };

  // `subprotocol`: offered in Sec-WebSocket-Protocol (e.g. foxglove.websocket.v1).
  bool connect(uint16_t port, const std::string& target = "/ws",
               const std::string& subprotocol = "") {
    try {
      if (!subprotocol.empty()) {
        ws_.set_option(boost::beast::websocket::stream_base::decorator(
            [subprotocol](boost::beast::websocket::request_type& req) {
              req.set(boost::beast::http::field::sec_websocket_protocol, subprotocol);
            }));
      }
      boost::asio::ip::tcp::resolver resolver(io_);
      boost::beast::get_lowest_layer(ws_).expires_after(std::chrono::seconds(10));
      boost::beast::get_lowest_layer(ws_).connect(
          resolver.resolve("127.0.0.1", std::to_string(port)));
      boost::beast::get_lowest_layer(ws_).expires_never();
      ws_.handshake("127.0.0.1", target);
      return true;
    } catch (const std::exception&) {
      return false;
    }
  }

  // The next message, or nullopt after `timeout` (the read stays pending
  // for the next call) or once the connection failed (closed() then holds).
  std::optional<Message> read(std::chrono::milliseconds timeout) {
    if (!pending_ && !closed_) {
      pending_ = true;
      buffer_.clear();
      ws_.async_read(buffer_, [this](boost::beast::error_code ec, size_t) {
        pending_ = false;
        if (ec) {
          closed_ = true;
          return;
        }
        ready_ = Message{ws_.got_binary(), boost::beast::buffers_to_string(buffer_.data())};
      });
    }
    io_.restart();
    io_.run_for(timeout);
    std::optional<Message> result = std::move(ready_);
    ready_.reset();
    return result;
  }

  bool closed() const { return closed_; }

  // Sends a text message (blocking); false if the connection failed.
  bool send_text(const std::string& text) {
    boost::beast::error_code ec;
    ws_.text(true);
    ws_.write(boost::asio::buffer(text), ec);
    return !ec;
  }

  void close() {
    boost::beast::error_code ignored;
    ws_.close(boost::beast::websocket::close_code::normal, ignored);
  }

 private:
  boost::asio::io_context io_;
  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_{io_};
  boost::beast::flat_buffer buffer_;
  std::optional<Message> ready_;
  bool pending_ = false;
  bool closed_ = false;
};

}  // namespace rgbd::test

#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/http.hpp>

namespace rgbd::viewer {

// A WebSocket upgrade request the web server hands over to another endpoint
// (the Foxglove server): the connection and the HTTP request read from it.
// On the web server's I/O thread.
struct WsUpgrade {
  boost::asio::ip::tcp::socket socket;
  boost::beast::http::request<boost::beast::http::string_body> request;
};

}  // namespace rgbd::viewer

#pragma once

// A W3C WebDriver session on Debian's headless Chromium through chromedriver,
// for tests that load the viewer's page in a real browser.

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/base64.hpp"
#include "tests/process_util.hpp"
#include "tests/web_client.hpp"

namespace rgbd::test {

inline constexpr const char* kChromium = "/usr/bin/chromium";
inline constexpr const char* kChromedriver = "/usr/bin/chromedriver";

// A port nobody listens on now (the kernel's choice), for a child to bind.
inline uint16_t free_tcp_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  uint16_t port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  ::close(fd);
  return port;
}

// One chromedriver process; sessions are browsers it starts.
class ChromeDriver {
 public:
  // Starts chromedriver and waits until it answers /status; empty on failure
  // (`why` tells).
  static std::unique_ptr<ChromeDriver> start(const std::string& log_file, std::string* why) {
    if (!std::filesystem::exists(kChromedriver) || !std::filesystem::exists(kChromium)) {
      *why =
          "chromium / chromedriver missing (Debian packages chromium, chromium-driver: "
          "deploy/install_deps.sh installs them)";
      return nullptr;
    }
    std::unique_ptr<ChromeDriver> d(new ChromeDriver());
    d->port_ = free_tcp_port();
    d->process_ = std::make_unique<ChildProcess>(
        std::vector<std::string>{kChromedriver, "--port=" + std::to_string(d->port_)}, log_file);
    for (int i = 0; i < 100; ++i) {
      if (http_get(d->port_, "/status").status == 200) return d;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    *why = "chromedriver did not answer: " + d->process_->output();
    return nullptr;
  }

  // A new headless browser; its id, or "" (and `why`) on failure.
  std::string new_session(std::string* why) {
    using nlohmann::json;
    // SwiftShader gives headless Chromium a software WebGL; root needs
    // --no-sandbox.
    const json caps = {
        {"capabilities",
         {{"alwaysMatch",
           {{"browserName", "chrome"},
            {"goog:chromeOptions",
             {{"binary", kChromium},
              {"args",
               {"--headless=new", "--no-sandbox", "--disable-dev-shm-usage",
                "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--window-size=1280,800",
                "--no-first-run", "--disable-extensions", "--disable-background-networking",
                "--disable-component-update", "--disable-default-apps", "--disable-sync",
                "--metrics-recording-only", "--no-default-browser-check"}}}}}}}}};
    const HttpReply reply =
        http_request("127.0.0.1", port_, "POST", "/session", caps.dump(), std::chrono::seconds(60));
    if (reply.status != 200) {
      *why = "new session: HTTP " + std::to_string(reply.status) + ": " + reply.body;
      return "";
    }
    sessions_.push_back(json::parse(reply.body)["value"]["sessionId"].get<std::string>());
    return sessions_.back();
  }

  // Closes every browser it started, so none outlives the test.
  ~ChromeDriver() {
    for (const std::string& s : sessions_) close_session(s);
    process_->signal(SIGTERM);
    process_->wait(std::chrono::seconds(5));
  }

  bool navigate(const std::string& session, const std::string& url) {
    return command(session, "POST", "/url", nlohmann::json{{"url", url}}).has_value();
  }

  // Runs `script` (a function body) in the page; its return value.
  std::optional<nlohmann::json> execute(const std::string& session, const std::string& script) {
    return command(session, "POST", "/execute/sync",
                   nlohmann::json{{"script", script}, {"args", nlohmann::json::array()}});
  }

  // The page as PNG, written to `path`; false on failure.
  bool screenshot(const std::string& session, const std::string& path) {
    auto value = command(session, "GET", "/screenshot", nullptr);
    if (!value || !value->is_string()) return false;
    std::ofstream(path, std::ios::binary) << base64_decode(value->get<std::string>());
    return true;
  }

  void close_session(const std::string& session) {
    (void)http_request("127.0.0.1", port_, "DELETE", "/session/" + session);
  }

  std::string output() const { return process_->output(); }
  std::string last_error() const { return last_error_; }

 private:
  ChromeDriver() = default;

  std::optional<nlohmann::json> command(const std::string& session, const std::string& method,
                                        const std::string& path, const nlohmann::json& body) {
    const HttpReply reply =
        http_request("127.0.0.1", port_, method, "/session/" + session + path,
                     body.is_null() ? "" : body.dump(), std::chrono::seconds(60));
    if (reply.status != 200) {
      last_error_ =
          method + " " + path + ": HTTP " + std::to_string(reply.status) + " " + reply.body;
      return std::nullopt;
    }
    return nlohmann::json::parse(reply.body)["value"];
  }

  uint16_t port_ = 0;
  std::unique_ptr<ChildProcess> process_;
  std::vector<std::string> sessions_;
  std::string last_error_;
};

}  // namespace rgbd::test

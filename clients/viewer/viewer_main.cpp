// slam_viewer: watches a mapping run. Subscribes to the SLAM server's poses,
// keyframes and graph, the map server's voxel updates and every process's
// status over DDS, and serves a web page (HTTP + WebSocket) that shows them
// live in 3-D to any number of browsers.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "clients/viewer/foxglove_server.hpp"
#include "clients/viewer/viewer_config.hpp"
#include "clients/viewer/viewer_model.hpp"
#include "clients/viewer/viewer_node.hpp"
#include "clients/viewer/web_server.hpp"
#include "clients/viewer/ws_upgrade.hpp"
#include "common/allocator_tuning.hpp"
#include "common/logging.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

}  // namespace

int main(int argc, char** argv) {
  rgbd::keep_frame_buffers_in_heap();
  std::string config_path;
  std::string log_level = "info";
  std::string name, bind, web_root, dds_xml, dds_profile;
  int port = -1;
  int64_t domain = -1;
  bool print_config = false;
  CLI::App app{
      "slam_viewer: a live web view (trajectory, keyframe clouds, OctoMap voxels, status) of a "
      "mapping run, for any number of browsers; read-only on DDS"};
  app.add_option("--config", config_path, "YAML configuration (deploy/config/slam_viewer.yaml)");
  app.add_option("--name", name, "viewer name shown in the page (overrides name)");
  app.add_option("--bind", bind, "HTTP address (overrides http.bind_address)");
  app.add_option("--port", port, "HTTP port, 0 = any free one (overrides http.port)");
  app.add_option("--web-root", web_root, "folder of the page (overrides http.web_root)");
  app.add_option("--domain", domain, "DDS domain id (overrides dds.domain)");
  app.add_option("--dds-xml", dds_xml, "Fast DDS XML profiles (overrides dds.xml)");
  app.add_option("--dds-profile", dds_profile, "participant profile (overrides dds.profile)");
  app.add_flag("--print-config", print_config, "print the effective configuration and exit");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (!rgbd::set_log_level(log_level)) {
    std::fprintf(stderr, "slam_viewer: unknown log level '%s'\n", log_level.c_str());
    return 2;
  }
  auto loaded = rgbd::viewer::ViewerConfig::load(config_path);
  if (!loaded) {
    std::fprintf(stderr, "slam_viewer: %s\n", loaded.error().c_str());
    return 2;
  }
  rgbd::viewer::ViewerConfig config = *loaded;
  if (!name.empty()) config.name = name;
  if (!bind.empty()) config.http.bind_address = bind;
  if (port >= 0) config.http.port = port;
  if (!web_root.empty()) config.http.web_root = web_root;
  if (domain >= 0) config.dds.domain = static_cast<uint32_t>(domain);
  if (!dds_xml.empty()) config.dds.xml = dds_xml;
  if (!dds_profile.empty()) config.dds.profile = dds_profile;
  if (rgbd::Status valid = config.validate(); !valid) {
    std::fprintf(stderr, "slam_viewer: %s\n", valid.error().c_str());
    return 2;
  }
  if (print_config) {
    std::printf("%s\n", config.to_yaml().c_str());
    return 0;
  }
  auto log = rgbd::get_logger("slam_viewer");

  rgbd::viewer::CloudOptions cloud;
  cloud.pixel_step = config.cloud.pixel_step;
  cloud.max_range_m = config.cloud.max_range_m;
  cloud.max_poses = config.browsers.max_poses;
  // The model's sink needs the server and the server's snapshot handler the
  // model: the sink reads this pointer, set once the server runs.
  std::atomic<rgbd::viewer::WebServer*> web{nullptr};
  // The Foxglove endpoint runs on the web server's I/O thread.
  std::unique_ptr<rgbd::viewer::FoxgloveServer> foxglove;
  if (config.foxglove.enabled) {
    rgbd::viewer::FoxgloveOptions fox;
    fox.name = config.name;
    fox.max_queue_bytes = static_cast<size_t>(config.foxglove.max_queue_mb) << 20;
    fox.flush_period_s = config.foxglove.flush_period_s;
    fox.channels.max_poses = config.browsers.max_poses;
    foxglove = std::make_unique<rgbd::viewer::FoxgloveServer>(fox, [&](std::function<void()> work) {
      if (auto* server = web.load()) server->post(std::move(work));
    });
  }
  rgbd::viewer::ViewerModel model(config.name, cloud, [&](const rgbd::viewer::WireMessagePtr& m) {
    if (auto* server = web.load()) {
      server->broadcast(m);
      if (foxglove) foxglove->publish(m);
    }
  });
  if (foxglove) {
    model.set_keyframe_observer([&](const rgbd::KeyframeRecord& k) {
      if (k.frame.color_codec == rgbd::codec::ColorCodec::kJpeg)
        foxglove->publish_image(k.frame.stamp_ns, k.frame.color);
    });
  }

  const auto started = std::chrono::steady_clock::now();
  auto uptime_s = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  };
  auto browser_counters = [&] {
    rgbd::viewer::BrowserCounters b;
    if (auto* server = web.load()) {
      const auto c = server->counters();
      b.browsers = c.sessions_open;
      b.resyncs = c.resyncs;
    }
    return b;
  };

  rgbd::viewer::WebServerOptions http;
  http.bind_address = config.http.bind_address;
  http.port = static_cast<uint16_t>(config.http.port);
  http.web_root = config.web_root_path();
  http.three_root = (std::filesystem::path(http.web_root) / "node_modules" / "three").string();
  http.max_queue_bytes = static_cast<size_t>(config.browsers.max_queue_mb) << 20;
  rgbd::viewer::WebServer::Handlers handlers;
  handlers.snapshot = [&](uint64_t session) { return model.snapshot(session); };
  handlers.state_json = [&] { return model.counters_json(browser_counters(), uptime_s()); };
  if (foxglove) {
    handlers.upgrade_path = config.foxglove.path;
    handlers.upgrade = [&](rgbd::viewer::WsUpgrade&& upgrade) {
      foxglove->accept(std::move(upgrade));
    };
  }
  auto server = rgbd::viewer::WebServer::start(http, std::move(handlers));
  if (!server) {
    std::fprintf(stderr, "slam_viewer: %s\n", server.error().c_str());
    return 1;
  }
  web = server->get();

  rgbd::viewer::ViewerNodeOptions node_options;
  node_options.dds_xml = config.dds_xml_path();
  node_options.dds_profile = config.dds.profile;
  node_options.domain = config.dds.domain;
  node_options.keyframe_history = config.dds.keyframe_history;
  node_options.batch_period = std::chrono::milliseconds(config.dds.batch_ms);
  // The Foxglove image channel carries the keyframes' JPEG as they come.
  node_options.keyframe_images = config.foxglove.enabled;
  // The tick only sends the counters: an idle viewer wakes once per period.
  node_options.tick_period = std::chrono::milliseconds(
      std::max<int64_t>(1, static_cast<int64_t>(config.browsers.counters_period_s * 1000.0)));
  auto node = rgbd::viewer::ViewerNode::create(node_options, model);
  if (!node) {
    std::fprintf(stderr, "slam_viewer: DDS: %s\n", node.error().c_str());
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  // Tests and scripts read this line for the port.
  log->info("serving http://{}:{}/ (viewer '{}')", config.http.bind_address, (*server)->port(),
            config.name);
  if (foxglove)
    log->info("Foxglove WebSocket: ws://{}:{}{}", config.http.bind_address, (*server)->port(),
              config.foxglove.path);

  auto last_counters = std::chrono::steady_clock::now();
  (*node)->run(g_stop, [&] {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_counters >= std::chrono::duration<double>(config.browsers.counters_period_s)) {
      last_counters = now;
      model.emit_counters(browser_counters(), uptime_s());
    }
    if (foxglove) foxglove->tick();
  });

  log->info("stopping");
  const auto web_counters = (*server)->counters();
  web = nullptr;
  server->reset();
  const auto m = model.counters();
  const auto d = (*node)->counters();
  std::fprintf(
      stderr,
      "viewer: %llu poses (%llu lost in DDS), %llu keyframes (%llu refused), %llu graphs "
      "(version %llu), %llu map updates (map version %llu, %llu voxels; %llu ignored, "
      "%llu gaps, %llu refused), %llu status samples\n",
      static_cast<unsigned long long>(m.poses), static_cast<unsigned long long>(d.poses_lost),
      static_cast<unsigned long long>(m.keyframes),
      static_cast<unsigned long long>(m.keyframes_refused),
      static_cast<unsigned long long>(m.graphs), static_cast<unsigned long long>(m.graph_version),
      static_cast<unsigned long long>(m.map_updates),
      static_cast<unsigned long long>(m.map_version), static_cast<unsigned long long>(m.voxels),
      static_cast<unsigned long long>(m.map_updates_ignored),
      static_cast<unsigned long long>(m.map_gaps),
      static_cast<unsigned long long>(m.map_updates_refused),
      static_cast<unsigned long long>(m.statuses));
  std::fprintf(stderr,
               "browsers: %llu sessions, %llu resyncs, %llu messages (%.1f MB) sent; %llu HTTP "
               "requests (%llu refused)\n",
               static_cast<unsigned long long>(web_counters.sessions_total),
               static_cast<unsigned long long>(web_counters.resyncs),
               static_cast<unsigned long long>(web_counters.messages_sent),
               web_counters.bytes_sent / 1e6,
               static_cast<unsigned long long>(web_counters.http_requests),
               static_cast<unsigned long long>(web_counters.http_refused));
  if (foxglove) {
    const auto f = foxglove->counters();
    std::string per_channel;
    for (const auto& c : rgbd::viewer::foxglove::channels())
      per_channel += " " + c.topic + "=" + std::to_string(f.sent[c.id]);
    std::fprintf(stderr,
                 "foxglove: %llu clients, %llu dropped to the latest state, %.1f MB sent;%s\n",
                 static_cast<unsigned long long>(f.sessions_total),
                 static_cast<unsigned long long>(f.drops), f.bytes_sent / 1e6, per_channel.c_str());
  }
  return 0;
}

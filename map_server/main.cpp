// map_server: the dense map (OctoMap) from the SLAM server's keyframes, kept
// consistent with the optimized graph, answering planners' queries over DDS.
// Saves the map (.bt and .ot) at shutdown (SIGINT/SIGTERM) and on request.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "common/allocator_tuning.hpp"
#include "common/logging.hpp"
#include "map_server/core/occupancy_map.hpp"
#include "map_server/dds/map_node.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

// "map.bt" -> "map.ot": the log-odds copy written beside the occupancy one.
std::string sibling(const std::string& path, const std::string& extension) {
  return std::filesystem::path(path).replace_extension(extension).string();
}

}  // namespace

int main(int argc, char** argv) {
  rgbd::keep_frame_buffers_in_heap();
  rgbd::map::MapNodeOptions node;
  node.dds_xml = RGBD_DEFAULT_DDS_XML;
  std::string config_path;
  std::string map_out;
  std::string load;
  std::string log_level = "info";
  double drain_timeout_s = 120.0;
  CLI::App app{
      "map_server: OctoMap from the SLAM server's keyframes (re-integrated when the graph moves "
      "them), answering planners' occupancy queries over DDS"};
  app.add_option("--config", config_path, "YAML configuration (deploy/config/map_server.yaml)");
  app.add_option("--domain", node.domain, "DDS domain id")->capture_default_str();
  app.add_option("--dds-xml", node.dds_xml, "Fast DDS XML profiles")->capture_default_str();
  app.add_option("--dds-profile", node.dds_profile, "participant profile")->capture_default_str();
  app.add_option("--map-out", map_out,
                 "write the map here at shutdown (.bt, plus the .ot beside it); its folder also "
                 "takes map_query save requests");
  app.add_option("--map-dir", node.map_dir,
                 "folder where map_query save requests may write (default: --map-out's)");
  auto* load_option =
      app.add_option("--load", load, "start from this .bt or .ot map (its keyframes are unknown)");
  bool resume = false;
  app.add_flag("--resume", resume,
               "after a crash: go on from the last autosave (autosave.path + \".state\", if it "
               "exists), taking the keyframe history's keyframes already in it as integrated")
      ->excludes(load_option);
  app.add_option("--drain-timeout", drain_timeout_s,
                 "at shutdown, seconds to wait for queued integration before saving")
      ->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  // The last map/updates waits for the same drain as the save.
  node.final_update_wait_s = drain_timeout_s;
  if (!rgbd::set_log_level(log_level)) {
    std::fprintf(stderr, "map_server: unknown log level '%s'\n", log_level.c_str());
    return 2;
  }
  auto log = rgbd::get_logger("map_server");
  auto config = rgbd::map::MapConfig::load(config_path);
  if (!config) {
    std::fprintf(stderr, "map_server: %s\n", config.error().c_str());
    return 2;
  }
  if (!map_out.empty() && std::filesystem::path(map_out).extension() != ".bt") {
    std::fprintf(stderr, "map_server: --map-out must name a .bt file\n");
    return 2;
  }
  if (node.map_dir.empty() && !map_out.empty()) {
    node.map_dir = std::filesystem::absolute(map_out).parent_path().string();
  }
  log->debug("configuration:\n{}", config->to_yaml());

  if (resume && config->autosave.path.empty()) {
    std::fprintf(stderr, "map_server: --resume needs autosave.path in the configuration\n");
    return 2;
  }

  rgbd::map::OccupancyMap map(*config);
  if (resume) {
    const std::string state = rgbd::map::OccupancyMap::resume_state_path(config->autosave.path);
    if (!std::filesystem::exists(state)) {
      log->info("resume: no saved state at {}, starting an empty map", state);
    } else if (rgbd::Status resumed = map.resume(state); !resumed) {
      std::fprintf(stderr, "map_server: resume: %s\n", resumed.error().c_str());
      return 2;
    } else {
      const rgbd::map::MapStats s = map.stats();
      log->info(
          "resumed from {}: map version {} (graph {}), {} nodes, {} keyframes awaiting their "
          "clouds from the keyframe history",
          state, s.version.map_version, s.version.graph_version, s.tree_nodes,
          s.keyframes_awaiting);
    }
  }
  if (!load.empty()) {
    if (rgbd::Status loaded = map.load(load); !loaded) {
      std::fprintf(stderr, "map_server: %s\n", loaded.error().c_str());
      return 2;
    }
    log->info("resumed the map from {}", load);
  }
  auto created = rgbd::map::MapNode::create(node, map);
  if (!created) {
    std::fprintf(stderr, "map_server: DDS: %s\n", created.error().c_str());
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  log->info("serving: frame '{}', resolution {} m, max range {} m", config->frame_id,
            config->tree.resolution_m, config->sensor.max_range_m);
  (*created)->run(g_stop);

  log->info("stopping: waiting for queued integration (up to {:.0f} s)", drain_timeout_s);
  if (!map.wait_idle(drain_timeout_s)) log->warn("integration still busy; saving what is there");
  int rc = 0;
  if (!map_out.empty()) {
    for (const std::string& path : {map_out, sibling(map_out, ".ot")}) {
      if (rgbd::Status saved = map.save(path); saved) {
        log->info("map written to {}", path);
      } else {
        std::fprintf(stderr, "map_server: %s\n", saved.error().c_str());
        rc = 1;
      }
    }
  }
  const rgbd::map::MapStats s = map.stats();
  const auto c = (*created)->counters();
  const rgbd::ProcessStatusRecord status = (*created)->status();
  std::string reasons;
  for (const auto& [reason, count] : status.rejected)
    reasons += " " + reason + "=" + std::to_string(count);
  std::fprintf(stderr,
               "map: version %llu (graph %llu), %zu keyframes (%llu integrated here, %llu "
               "resumed and back, %zu awaited, %llu missing), %zu nodes, tree %.1f MB, clouds %.1f "
               "MB; integration mean %.1f ms, max %.1f ms; %llu re-integrations (last %.0f ms, "
               "%llu keyframes re-integrated)\n",
               static_cast<unsigned long long>(s.version.map_version),
               static_cast<unsigned long long>(s.version.graph_version), s.keyframes,
               static_cast<unsigned long long>(s.keyframes_integrated),
               static_cast<unsigned long long>(s.keyframes_restored), s.keyframes_awaiting,
               static_cast<unsigned long long>(s.keyframes_restored_missing), s.tree_nodes,
               s.tree_memory_bytes / 1e6, s.cloud_memory_bytes / 1e6, s.mean_integration_ms,
               s.max_integration_ms, static_cast<unsigned long long>(s.reintegrations_completed),
               s.last_reintegration_ms, static_cast<unsigned long long>(s.keyframes_reintegrated));
  std::fprintf(
      stderr,
      "DDS: %llu keyframes received, %llu graphs received; %llu requests (%llu quick, %llu "
      "on the request thread), %llu replies, %llu refused; rejected:%s\n",
      static_cast<unsigned long long>(c.keyframes_received),
      static_cast<unsigned long long>(c.graphs_received),
      static_cast<unsigned long long>(c.requests),
      static_cast<unsigned long long>(c.requests_quick),
      static_cast<unsigned long long>(c.requests_queued),
      static_cast<unsigned long long>(c.replies),
      static_cast<unsigned long long>(c.requests_refused),
      reasons.empty() ? " none" : reasons.c_str());
  if (config->updates.period_s > 0.0) {
    const uint64_t deltas = c.updates_published - c.update_snapshots;
    std::fprintf(stderr,
                 "map/updates: %llu published (%llu snapshots, mean %.0f B; %llu deltas, mean "
                 "%.0f B), %llu failed; last %llu voxels; compute mean %.2f ms, max %.2f ms\n",
                 static_cast<unsigned long long>(c.updates_published),
                 static_cast<unsigned long long>(c.update_snapshots),
                 c.update_snapshots ? double(c.update_snapshot_bytes) / c.update_snapshots : 0.0,
                 static_cast<unsigned long long>(deltas),
                 deltas ? double(c.update_delta_bytes) / deltas : 0.0,
                 static_cast<unsigned long long>(c.update_publish_failures),
                 static_cast<unsigned long long>(c.update_voxels),
                 c.updates_published ? c.update_compute_ms / c.updates_published : 0.0,
                 c.update_compute_max_ms);
  }
  return rc;
}

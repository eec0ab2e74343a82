#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "common/process_status.hpp"
#include "common/result.hpp"
#include "map_server/core/occupancy_map.hpp"

namespace rgbd::map {

struct MapNodeOptions {
  std::string dds_xml;
  std::string dds_profile = "rgbd_one_host";
  uint32_t domain = 0;
  // Transient-local history asked of slam/keyframes (matches the SLAM server's).
  int32_t keyframe_history = 4096;
  double status_period_s = 1.0;
  std::string map_dir;  // where SAVE requests may write ("" = refused)
  // Costly requests (boxes, grids, maps, saves) waiting for the request
  // thread; one more is refused at once as busy (counted) instead of piling up.
  size_t max_queued_requests = 1024;
  // At the stop, how long run() waits for the map's queued integration so
  // that the last map/updates publication carries the final map.
  double final_update_wait_s = 120.0;
};

struct MapNodeCounters {
  uint64_t keyframes_received = 0;
  uint64_t keyframes_queued = 0;
  uint64_t graphs_received = 0;
  uint64_t graphs_queued = 0;
  uint64_t requests = 0;
  uint64_t requests_quick = 0;    // answered in the DDS thread (is_quick_request)
  uint64_t requests_queued = 0;   // answered on the request thread
  uint64_t requests_waiting = 0;  // now in the request thread's queue
  uint64_t replies = 0;
  uint64_t requests_refused = 0;
  // map/updates (config().updates):
  uint64_t updates_published = 0;
  uint64_t update_snapshots = 0;         // of updates_published
  uint64_t update_publish_failures = 0;  // the next one is then a snapshot
  uint64_t update_voxels = 0;            // occupied leaves in the last publication
  uint64_t update_snapshot_bytes = 0;    // serialized (CDR) payload, all snapshots
  uint64_t update_delta_bytes = 0;       // ... all deltas
  double update_compute_ms = 0.0;        // total: leaves taken from the tree, sorted, diffed
  double update_compute_max_ms = 0.0;    // the slowest publication
};

// The map server on DDS: slam/keyframes and slam/graph feed the
// OccupancyMap (integration runs on the map's worker), map/request is
// answered with map/reply (point batches and rays in the DDS thread that
// delivers them, the rest on a request thread of its own, whose queue is
// bounded: beyond it a request is refused as busy), map/status carries the
// counters (refusals by reason), and map/updates the occupied leaves for
// viewers: the map core's UpdatePolicy decides when and what (deltas, every
// n-th a snapshot, the writer's history depth), the node only sends what it
// is handed. DDS stays inside the .cpp.
class MapNode {
 public:
  static Result<std::unique_ptr<MapNode>> create(const MapNodeOptions& options, OccupancyMap& map);
  ~MapNode();
  MapNode(const MapNode&) = delete;
  MapNode& operator=(const MapNode&) = delete;

  // Serves until `stop`; calling thread (feeds the map and publishes
  // map/updates), plus the request thread it starts and joins. After the
  // stop it takes what DDS still delivered, waits for the map to integrate
  // it (final_update_wait_s) and publishes the final map/updates.
  void run(const std::atomic<bool>& stop);

  MapNodeCounters counters() const;
  ProcessStatusRecord status() const;

 private:
  MapNode();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::map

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
};

struct MapNodeCounters {
  uint64_t keyframes_received = 0;
  uint64_t keyframes_queued = 0;
  uint64_t graphs_received = 0;
  uint64_t graphs_queued = 0;
  uint64_t requests = 0;
  uint64_t replies = 0;
  uint64_t requests_refused = 0;
};

// The map server on DDS: slam/keyframes and slam/graph feed the
// OccupancyMap (integration runs on the map's worker), map/request is
// answered on a thread of its own with map/reply, and map/status carries
// the counters (refusals by reason). DDS stays inside the .cpp.
class MapNode {
 public:
  static Result<std::unique_ptr<MapNode>> create(const MapNodeOptions& options, OccupancyMap& map);
  ~MapNode();
  MapNode(const MapNode&) = delete;
  MapNode& operator=(const MapNode&) = delete;

  // Serves until `stop`; calling thread (feeds the map), plus the request
  // thread it starts and joins.
  void run(const std::atomic<bool>& stop);

  MapNodeCounters counters() const;
  ProcessStatusRecord status() const;

 private:
  MapNode();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::map

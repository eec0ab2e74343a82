#pragma once

// The map core's statistics. The query vocabulary (requests, answers,
// MapVersion, the MapQuery interface) is shared with the planner client:
// common/map_query.hpp.

#include <cstddef>
#include <cstdint>
#include <string>

#include "common/map_query.hpp"

namespace rgbd::map {

// --- statistics -------------------------------------------------------------
struct MapStats {
  MapVersion version;
  double resolution_m = 0.0;
  // The published tree (the map keeps two such trees, see OccupancyMap).
  size_t tree_nodes = 0;
  size_t tree_memory_bytes = 0;  // octomap's memoryUsage()
  size_t keyframes = 0;          // keyframes in the map (their clouds are kept)
  size_t cloud_memory_bytes = 0;
  // Everything the map holds: both copies of the tree, a loaded base tree,
  // the clouds (the tree figure estimated from the published copy).
  size_t total_memory_bytes = 0;
  size_t queued = 0;  // keyframes / graphs / loads waiting for the worker
  // The bounded queue (see OccupancyMap): at most queue_capacity keyframes
  // wait; a keyframe submitted to a full queue waits for room. Those waits
  // and the time the submitters spent in them:
  size_t queue_capacity = 0;
  uint64_t queue_full_waits = 0;
  double queue_full_wait_ms = 0.0;
  bool reintegrating = false;
  bool has_loaded_base = false;  // a loaded file lies under the keyframes

  uint64_t keyframes_integrated = 0;  // into the live map
  // After OccupancyMap::resume: restored keyframes whose clouds came back
  // (not integrated again), those still awaited, and those given up on.
  uint64_t keyframes_restored = 0;
  size_t keyframes_awaiting = 0;
  uint64_t keyframes_restored_missing = 0;
  uint64_t keyframes_rejected = 0;
  uint64_t graphs_received = 0;
  uint64_t graphs_applied = 0;          // evaluated (a newer one may have replaced a queued one)
  uint64_t reintegrations_started = 0;  // graphs that moved some keyframe beyond the thresholds
  uint64_t reintegrations_completed = 0;
  uint64_t keyframes_reintegrated = 0;  // keyframe integrations done by re-integrations
  size_t last_moved_keyframes = 0;      // beyond the thresholds in the last graph applied

  double last_integration_ms = 0.0;  // ray casting + first tree update + publication
  double mean_integration_ms = 0.0;
  double max_integration_ms = 0.0;
  double last_reintegration_ms = 0.0;  // from the graph's evaluation to the swap
  uint64_t saves = 0;
  std::string last_save_error;
};

}  // namespace rgbd::map

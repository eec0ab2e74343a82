#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "clients/planner/local_occupancy.hpp"
#include "clients/planner/planner_client.hpp"
#include "common/result.hpp"

namespace rgbd::planner {

struct MirrorCounters {
  uint64_t updates = 0;          // map/updates samples received
  uint64_t updates_refused = 0;  // that did not decode or did not fit (gap, inconsistent)
  uint64_t checks = 0;           // points checked
  VoxelMirrorCounters mirror;
};

// A planner's local occupancy mirror: subscribes to the map server's
// map/updates (transient local: a late planner gets a snapshot and the
// deltas after it) and answers point occupancy checks from its own copy
// (LocalOccupancy), so that high-rate checks never cross the wire. Answers
// are those of the map server's points query for the map version they name,
// which trails the server's by at most its update period
// (map_server.yaml `updates.period_s`). Thread-safe.
class OccupancyMirror {
 public:
  // The DDS settings of `options` (xml, profile, domain); its client id and
  // timeouts are not used.
  static Result<std::unique_ptr<OccupancyMirror>> connect(const ClientOptions& options);
  ~OccupancyMirror();
  OccupancyMirror(const OccupancyMirror&) = delete;
  OccupancyMirror& operator=(const OccupancyMirror&) = delete;

  Result<OccupiedAnswer> occupied(const std::vector<Eigen::Vector3d>& points) const;
  // Waits until the mirror is in sync at map version >= `map_version`.
  bool wait_for_version(uint64_t map_version, std::chrono::milliseconds timeout) const;
  MapVersion version() const;
  bool in_sync() const;
  size_t occupied_leaves() const;
  MirrorCounters counters() const;

 private:
  OccupancyMirror();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::planner

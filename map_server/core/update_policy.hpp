#pragma once

// The map/updates publication policy: when the map server publishes its
// occupied leaves, whether as a snapshot or a delta, and what the delta
// holds. Plain data in (the time, the map's version, its occupied leaves),
// "what to publish" out (a MapUpdateRecord); the DDS node only sends what it
// is handed and says whether the write went out.

#include <chrono>
#include <cstdint>
#include <optional>
#include <vector>

#include "common/map_query.hpp"
#include "common/map_update.hpp"
#include "map_server/core/map_config.hpp"

namespace rgbd::map {

class OccupancyMap;

// Cadence: at most one publication per config.period_s, and only when the
// map changed since the last one (the very first always goes out, so that a
// viewer learns an empty map is empty). Kinds: publications 1, 1 + n,
// 1 + 2n, ... (n = config.snapshot_every) are snapshots (every occupied
// leaf), the others deltas from the previous publication; after a failed
// send the next one is a snapshot too: readers that missed a delta see a gap
// and wait for it. With a writer history of history_depth() = 2n samples a
// late joiner always finds a snapshot and every delta after it. One owner
// (the node's publishing thread): not thread-safe.
class UpdatePolicy {
 public:
  using Clock = std::chrono::steady_clock;

  UpdatePolicy(const MapConfig::Updates& config, double resolution_m);

  bool enabled() const { return config_.period_s > 0.0; }
  // Transient-local history of the map/updates writer.
  int32_t history_depth() const { return 2 * config_.snapshot_every; }

  // True on the first call and then once config.period_s has passed since
  // the last true; a true starts the next period.
  bool due(Clock::time_point now);

  // Whether the map at this version needs a publication: nothing published
  // yet, or another version than the last publication's.
  bool changed(uint64_t map_version) const;

  // The next publication of the map at `version` whose occupied leaves
  // (common/voxel_key.hpp, sorted ascending, no duplicates) are `leaves`.
  // It counts as published from here on (the sequence advances whatever
  // became of the send; report that with sent()).
  MapUpdateRecord next(const MapVersion& version, std::vector<uint64_t> leaves);

  // What became of the last next()'s send: false makes the next publication
  // a snapshot.
  void sent(bool ok);

  // next() for the map's published tree if changed(): the leaves are copied
  // under OccupancyMap::read_tree, sorted and diffed after it let go of the
  // tree. Nothing when the map did not change.
  std::optional<MapUpdateRecord> next(const OccupancyMap& map);

  uint64_t sequence() const { return sequence_; }        // of the last publication (0: none)
  uint64_t map_version() const { return map_version_; }  // ... and its map version

 private:
  MapConfig::Updates config_;
  double resolution_m_ = 0.0;
  std::optional<Clock::time_point> last_due_;
  uint64_t sequence_ = 0;
  uint64_t map_version_ = 0;
  std::vector<uint64_t> leaves_;  // sorted, as last published
  bool force_snapshot_ = false;
};

}  // namespace rgbd::map

#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/result.hpp"

namespace rgbd {

// map/updates as plain data (the DDS layer converts it): the occupied leaves
// of the map server's tree, packed as common/voxel_key.hpp says. The server
// publishes deltas between its publications and, every n-th publication, a
// snapshot, so that a receiver joining late (or after a lost sample) can
// start over from the history it is given.
enum class MapUpdateKind { kDelta, kSnapshot };
const char* to_string(MapUpdateKind kind);

struct MapUpdateRecord {
  uint64_t sequence = 0;  // publication counter of one map server, from 1
  MapUpdateKind kind = MapUpdateKind::kDelta;
  // kDelta: the map_version the delta applies to (the previous publication).
  // kSnapshot: the previous publication's map_version too (0 on the first),
  // for information only: a snapshot applies to anything.
  uint64_t from_map_version = 0;
  uint64_t map_version = 0;
  uint64_t graph_version = 0;
  double resolution = 0.0;        // metres, the map's voxel edge
  std::vector<uint64_t> added;    // sorted ascending; kSnapshot: every occupied leaf
  std::vector<uint64_t> removed;  // sorted ascending; empty in a kSnapshot
  uint64_t occupied_total = 0;    // leaves at map_version, for the receiver to check
};

// What a receiver can check without its own state: a finite resolution > 0,
// valid keys (voxel_key_valid) sorted strictly ascending, added and removed
// disjoint, no removed keys and occupied_total == added.size() in a
// snapshot, map_version > from_map_version in a delta. Any thread.
Status validate(const MapUpdateRecord& record);

// What one update did to a VoxelMirror, for a viewer to pass on.
struct VoxelChange {
  enum Outcome {
    kApplied,  // the mirror changed as below (a snapshot or an in-order delta)
    kIgnored,  // nothing to do: no snapshot yet, stale, or waiting for a snapshot
    kGap,      // a delta from past the mirror's version: out of sync until a snapshot
    kRefused,  // invalid, or inconsistent with the mirror: out of sync until a snapshot
  };
  Outcome outcome = kIgnored;
  // kApplied: true when the receiver must clear everything first (then
  // `added` holds every occupied leaf); false when added/removed are the
  // change against what the mirror held before.
  bool reset = false;
  std::vector<uint64_t> added;    // sorted ascending
  std::vector<uint64_t> removed;  // sorted ascending
  std::string reason;             // why not applied (empty when applied)
};

struct VoxelMirrorCounters {
  uint64_t snapshots = 0;  // applied snapshots (resets and in-sync ones)
  uint64_t deltas = 0;     // applied deltas
  uint64_t ignored = 0;
  uint64_t gaps = 0;
  uint64_t refused = 0;
};

// The receiving end of map/updates: the set of occupied leaves at one
// map_version, kept in step with the server. Starts out of sync; the first
// snapshot brings it in sync, in-order deltas keep it there, and a gap or an
// inconsistent delta drops it out of sync until the next snapshot (so a
// receiver never shows a set the server never had). A snapshot while in sync
// is reported as its difference to the current set, so that viewers stay
// incremental. Not thread-safe: one owner (the viewer locks around it).
class VoxelMirror {
 public:
  VoxelChange apply(const MapUpdateRecord& record);

  // Map version of voxels() (0 before the first snapshot).
  uint64_t version() const { return version_; }
  uint64_t graph_version() const { return graph_version_; }
  // Occupied leaves at version(), sorted ascending.
  const std::vector<uint64_t>& voxels() const { return voxels_; }
  bool in_sync() const { return in_sync_; }
  // Metres; 0 before the first snapshot.
  double resolution() const { return resolution_; }
  // Sequence of the last update applied (0 before any).
  uint64_t last_sequence() const { return last_sequence_; }
  const VoxelMirrorCounters& counters() const { return counters_; }

 private:
  VoxelChange apply_snapshot(const MapUpdateRecord& record);
  VoxelChange apply_delta(const MapUpdateRecord& record);
  VoxelChange not_applied(VoxelChange::Outcome outcome, std::string reason);

  std::vector<uint64_t> voxels_;
  uint64_t version_ = 0;
  uint64_t graph_version_ = 0;
  double resolution_ = 0.0;
  uint64_t last_sequence_ = 0;
  bool in_sync_ = false;
  bool had_snapshot_ = false;
  VoxelMirrorCounters counters_;
};

}  // namespace rgbd

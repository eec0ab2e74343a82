#include "common/map_update.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <utility>

#include "common/voxel_key.hpp"

namespace rgbd {

namespace {

// Empty when every key is valid and the list strictly ascends; otherwise the
// first offence, named after `what`.
std::string check_keys(const std::vector<uint64_t>& keys, const char* what) {
  for (size_t i = 0; i < keys.size(); ++i) {
    if (!voxel_key_valid(keys[i])) {
      return std::string(what) + "[" + std::to_string(i) + "] = " + std::to_string(keys[i]) +
             " is not a valid voxel key";
    }
    if (i > 0 && keys[i] <= keys[i - 1]) {
      return std::string(what) + " is not strictly ascending at index " + std::to_string(i);
    }
  }
  return {};
}

// Both sorted ascending.
bool intersect(const std::vector<uint64_t>& a, const std::vector<uint64_t>& b) {
  auto i = a.begin();
  auto j = b.begin();
  while (i != a.end() && j != b.end()) {
    if (*i < *j) {
      ++i;
    } else if (*j < *i) {
      ++j;
    } else {
      return true;
    }
  }
  return false;
}

// How many of `keys` (sorted) are in `set` (sorted).
size_t count_present(const std::vector<uint64_t>& set, const std::vector<uint64_t>& keys) {
  size_t n = 0;
  auto s = set.begin();
  for (uint64_t k : keys) {
    s = std::lower_bound(s, set.end(), k);
    if (s == set.end()) break;
    if (*s == k) ++n;
  }
  return n;
}

std::vector<uint64_t> minus(const std::vector<uint64_t>& a, const std::vector<uint64_t>& b) {
  std::vector<uint64_t> out;
  out.reserve(a.size());
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  return out;
}

}  // namespace

const char* to_string(MapUpdateKind kind) {
  switch (kind) {
    case MapUpdateKind::kDelta:
      return "delta";
    case MapUpdateKind::kSnapshot:
      return "snapshot";
  }
  return "unknown";
}

Status validate(const MapUpdateRecord& r) {
  if (!std::isfinite(r.resolution) || !(r.resolution > 0.0)) {
    return Status::failure("resolution " + std::to_string(r.resolution) + " is not > 0");
  }
  if (std::string e = check_keys(r.added, "added"); !e.empty()) return Status::failure(e);
  if (std::string e = check_keys(r.removed, "removed"); !e.empty()) return Status::failure(e);
  if (r.kind == MapUpdateKind::kSnapshot) {
    if (!r.removed.empty()) return Status::failure("a snapshot with removed keys");
    if (r.occupied_total != r.added.size()) {
      return Status::failure("snapshot occupied_total " + std::to_string(r.occupied_total) +
                             " != " + std::to_string(r.added.size()) + " keys");
    }
  } else {
    if (r.map_version <= r.from_map_version) {
      return Status::failure("delta to map version " + std::to_string(r.map_version) +
                             " from version " + std::to_string(r.from_map_version) +
                             " does not go forward");
    }
    // A key both added and removed has no one meaning (which comes first?).
    if (intersect(r.added, r.removed)) return Status::failure("a key both added and removed");
  }
  return Status::success();
}

VoxelChange VoxelMirror::not_applied(VoxelChange::Outcome outcome, std::string reason) {
  VoxelChange change;
  change.outcome = outcome;
  change.reason = std::move(reason);
  switch (outcome) {
    case VoxelChange::kIgnored:
      ++counters_.ignored;
      break;
    case VoxelChange::kGap:
      ++counters_.gaps;
      in_sync_ = false;
      break;
    case VoxelChange::kRefused:
      ++counters_.refused;
      in_sync_ = false;
      break;
    case VoxelChange::kApplied:
      break;
  }
  return change;
}

VoxelChange VoxelMirror::apply(const MapUpdateRecord& record) {
  // An invalid record may have been meant to apply: what the mirror holds
  // can no longer be trusted to equal the server's.
  if (Status s = validate(record); !s) return not_applied(VoxelChange::kRefused, s.error());
  return record.kind == MapUpdateKind::kSnapshot ? apply_snapshot(record) : apply_delta(record);
}

VoxelChange VoxelMirror::apply_snapshot(const MapUpdateRecord& r) {
  VoxelChange change;
  change.outcome = VoxelChange::kApplied;
  // Keys are only comparable at the same resolution (a restarted server may
  // use another one).
  if (in_sync_ && r.resolution == resolution_) {
    change.added = minus(r.added, voxels_);
    change.removed = minus(voxels_, r.added);
  } else {
    change.reset = true;
    change.added = r.added;
  }
  voxels_ = r.added;
  version_ = r.map_version;
  graph_version_ = r.graph_version;
  resolution_ = r.resolution;
  last_sequence_ = r.sequence;
  in_sync_ = true;
  had_snapshot_ = true;
  ++counters_.snapshots;
  return change;
}

VoxelChange VoxelMirror::apply_delta(const MapUpdateRecord& r) {
  const std::string span =
      std::to_string(r.from_map_version) + " -> " + std::to_string(r.map_version);
  if (!had_snapshot_) return not_applied(VoxelChange::kIgnored, "delta before the first snapshot");
  if (!in_sync_) return not_applied(VoxelChange::kIgnored, "out of sync, waiting for a snapshot");
  const std::string at = "mirror at version " + std::to_string(version_);
  // Older than what the mirror holds: typically a transient-local history
  // replaying deltas the snapshot already contains.
  if (r.from_map_version < version_) {
    return not_applied(VoxelChange::kIgnored, "stale delta " + span + ", " + at);
  }
  if (r.from_map_version > version_) {
    return not_applied(VoxelChange::kGap, "delta " + span + " after a gap, " + at);
  }
  if (r.resolution != resolution_) {
    return not_applied(VoxelChange::kRefused, "delta " + span + " at resolution " +
                                                  std::to_string(r.resolution) + ", " + at +
                                                  " has " + std::to_string(resolution_));
  }
  const size_t removed_present = count_present(voxels_, r.removed);
  if (removed_present != r.removed.size()) {
    return not_applied(VoxelChange::kRefused,
                       "delta " + span + " removes " +
                           std::to_string(r.removed.size() - removed_present) +
                           " keys the mirror does not hold");
  }
  if (const size_t clash = count_present(voxels_, r.added); clash != 0) {
    return not_applied(VoxelChange::kRefused, "delta " + span + " adds " + std::to_string(clash) +
                                                  " keys the mirror already holds");
  }
  const uint64_t total = voxels_.size() - r.removed.size() + r.added.size();
  if (total != r.occupied_total) {
    return not_applied(VoxelChange::kRefused, "delta " + span + " leaves " + std::to_string(total) +
                                                  " voxels, the server " +
                                                  std::to_string(r.occupied_total));
  }
  std::vector<uint64_t> kept = minus(voxels_, r.removed);
  std::vector<uint64_t> next;
  next.reserve(total);
  std::merge(kept.begin(), kept.end(), r.added.begin(), r.added.end(), std::back_inserter(next));
  voxels_ = std::move(next);
  version_ = r.map_version;
  graph_version_ = r.graph_version;
  last_sequence_ = r.sequence;
  ++counters_.deltas;
  VoxelChange change;
  change.outcome = VoxelChange::kApplied;
  change.added = r.added;
  change.removed = r.removed;
  return change;
}

}  // namespace rgbd

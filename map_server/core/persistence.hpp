#pragma once

// Internal to rgbd_map_core: OccupancyMap's files. Saving the published
// tree on request (any thread), reading a map file for load() and a resume
// state for resume(), and the periodic autosave (the map file plus the
// resume state beside it, written by the integration worker between jobs).

#include <chrono>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/result.hpp"
#include "common/types.hpp"
#include "map_server/core/map_config.hpp"
#include "map_server/core/map_files.hpp"
#include "map_server/core/tree_pair.hpp"

namespace rgbd::map::detail {

// .bt (writeBinaryConst) or .ot (write) by extension, through a temporary
// file and a rename. Serializes under the front's shared lock, writes after
// releasing it: the disk never holds up the worker.
Status save_published(const TreePair& trees, const std::string& path);

// load(): the file's tree, which also stays underneath as the base.
Result<ResumeState> read_map_for_load(const std::string& path, const MapConfig& config);

// The periodic autosave. One owner: the integration worker (and, after it
// stopped, the map's destructor for the last one). No lock: nothing else
// touches it.
class Autosave {
 public:
  using Clock = std::chrono::steady_clock;
  explicit Autosave(const MapConfig& config);

  bool enabled() const;  // a path and a period
  // When the next one is due (for the worker's wait); only if enabled().
  Clock::time_point next_due() const { return next_; }

  // Writes the map file and the resume state if due (or `force`) and the
  // published version is not the one saved last; both come from one read of
  // the tree, so they hold the same version. `integrated`: every keyframe in
  // the published tree with the pose it was integrated at, in id order;
  // base_ot: the loaded base (.ot bytes) or null. Failures are logged and
  // kept in last_error().
  void maybe_save(const TreePair& trees, const std::vector<std::pair<int64_t, Pose>>& integrated,
                  const std::string* base_ot, bool force);

  uint64_t saves() const { return saves_; }
  const std::string& last_error() const { return last_error_; }

 private:
  Status write(const TreePair& trees, const std::vector<std::pair<int64_t, Pose>>& integrated,
               const std::string* base_ot, uint64_t* saved_version) const;

  std::string path_;
  double period_s_ = 0.0;
  Clock::time_point next_;
  uint64_t last_saved_version_ = 0;
  uint64_t saves_ = 0;
  std::string last_error_;
};

}  // namespace rgbd::map::detail

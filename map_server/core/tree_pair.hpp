#pragma once

// Internal to rgbd_map_core: the double-buffered tree of OccupancyMap (see
// its class comment). Two copies of the OcTree; queries read the published
// one (the front) under its slot's shared lock, the one writer (the
// integration worker) changes the other one (the back), publishes it with a
// new map_version and then brings the old front up to date once the queries
// still on it are done. Every reader therefore sees exactly one version.
//
// Locks, all owned here: select_mutex_ guards which slot is the front and
// the published version (held only to pick the front and lock its slot, or
// to switch); each slot's shared_mutex guards its tree (shared: readers,
// exclusive: the writer, on the back only). Lock order: select_mutex_ then a
// slot. The writer never waits on the front's lock, so readers never wait
// for an update.

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <utility>

#include <octomap/OcTree.h>

#include "common/map_query.hpp"
#include "common/thread_annotations.hpp"
#include "map_server/core/key_update.hpp"
#include "map_server/core/map_config.hpp"

namespace rgbd::map::detail {

class TreePair {
 public:
  explicit TreePair(const MapConfig& config);  // two empty trees
  TreePair(const TreePair&) = delete;
  TreePair& operator=(const TreePair&) = delete;

  // --- any thread ---
  // f(front tree, its version) under the front slot's shared lock: the
  // writer's next publication waits while f runs.
  template <typename F>
  auto read(F&& f) const {
    std::shared_lock<std::shared_mutex> lock;
    const octomap::OcTree* tree = nullptr;
    MapVersion version;
    {
      MutexLock select(select_mutex_);
      const Slot& slot = slots_[front_];
      lock = std::shared_lock<std::shared_mutex>(slot.mutex);
      tree = slot.tree.get();
      version = published_;
    }
    return f(*tree, version);
  }
  MapVersion version() const;

  // Size of the published tree and its version; computed once per map
  // version (memoryUsage() walks the whole tree) and cached without a lock
  // of its own.
  struct Size {
    MapVersion version;
    size_t nodes = 0;
    size_t memory_bytes = 0;
  };
  Size size() const;

  // --- the writer (one thread) ---
  // Applies `update` to the back, publishes it (map_version + 1), calls
  // published(), then applies `update` to the other copy.
  template <typename F>
  void apply(const KeyUpdate& update, F&& published) {
    const int back = 1 - front_index();
    {
      std::unique_lock<std::shared_mutex> lock(slots_[back].mutex);
      apply_key_update(*slots_[back].tree, update);
    }
    switch_front(back, nullptr);
    published();
    // Waits only for queries that began on this slot before the switch.
    std::unique_lock<std::shared_mutex> lock(slots_[1 - back].mutex);
    apply_key_update(*slots_[1 - back].tree, update);
  }
  // Publishes `tree` in place of the map (map_version + 1, graph_version),
  // then makes the other copy equal to it.
  void install(std::unique_ptr<octomap::OcTree> tree, uint64_t graph_version);
  void set_graph_version(uint64_t graph_version);
  // map_version becomes at least `at_least` (a resumed map goes on from its
  // saved version, so that no reader sees one twice).
  void raise_map_version(uint64_t at_least);

 private:
  struct Slot {
    mutable std::shared_mutex mutex;
    std::unique_ptr<octomap::OcTree> tree;
  };
  int front_index() const;
  // Makes `slot` the front; sets graph_version when given.
  void switch_front(int slot, const uint64_t* graph_version);

  std::array<Slot, 2> slots_;
  mutable Mutex select_mutex_;
  int front_ GUARDED_BY(select_mutex_) = 0;
  MapVersion published_ GUARDED_BY(select_mutex_);
  // The last size() computed; replaced whole (std::atomic_load/store).
  struct CachedSize {
    uint64_t map_version = ~uint64_t{0};
    size_t nodes = 0;
    size_t memory_bytes = 0;
  };
  mutable std::shared_ptr<const CachedSize> size_;
};

}  // namespace rgbd::map::detail

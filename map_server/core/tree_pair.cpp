#include "map_server/core/tree_pair.hpp"

#include <algorithm>

#include "map_server/core/map_files.hpp"

namespace rgbd::map::detail {

TreePair::TreePair(const MapConfig& config) : size_(std::make_shared<const CachedSize>()) {
  for (Slot& s : slots_) s.tree = make_tree(config);
}

MapVersion TreePair::version() const {
  MutexLock select(select_mutex_);
  return published_;
}

TreePair::Size TreePair::size() const {
  return read([this](const octomap::OcTree& tree, const MapVersion& v) {
    std::shared_ptr<const CachedSize> cached = std::atomic_load(&size_);
    if (cached->map_version != v.map_version) {
      // Two readers may both compute it for a new version: the same figures.
      auto fresh = std::make_shared<CachedSize>();
      fresh->map_version = v.map_version;
      fresh->nodes = tree.size();
      fresh->memory_bytes = tree.memoryUsage();
      cached = fresh;
      std::atomic_store(&size_, cached);
    }
    Size out;
    out.version = v;
    out.nodes = cached->nodes;
    out.memory_bytes = cached->memory_bytes;
    return out;
  });
}

int TreePair::front_index() const {
  MutexLock select(select_mutex_);
  return front_;
}

void TreePair::switch_front(int slot, const uint64_t* graph_version) {
  MutexLock select(select_mutex_);
  front_ = slot;
  ++published_.map_version;
  if (graph_version) published_.graph_version = *graph_version;
}

void TreePair::install(std::unique_ptr<octomap::OcTree> tree, uint64_t graph_version) {
  const int back = 1 - front_index();
  {
    std::unique_lock<std::shared_mutex> lock(slots_[back].mutex);
    slots_[back].tree.swap(tree);
  }
  tree.reset();  // the old tree is freed outside the lock
  switch_front(back, &graph_version);
  // Copying reads the now-published tree alongside the queries (const).
  auto copy = std::make_unique<octomap::OcTree>(*slots_[back].tree);
  std::unique_lock<std::shared_mutex> lock(slots_[1 - back].mutex);
  slots_[1 - back].tree.swap(copy);
}

void TreePair::set_graph_version(uint64_t graph_version) {
  MutexLock select(select_mutex_);
  published_.graph_version = graph_version;
}

void TreePair::raise_map_version(uint64_t at_least) {
  MutexLock select(select_mutex_);
  published_.map_version = std::max(published_.map_version, at_least);
}

}  // namespace rgbd::map::detail

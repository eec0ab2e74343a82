#include "map_server/core/key_update.hpp"

#include <algorithm>
#include <array>
#include <iterator>

namespace rgbd::map::detail {

namespace {

constexpr unsigned kTreeDepth = 16;

uint64_t spread_bits(uint64_t x) {
  x &= 0xffffULL;
  x = (x | x << 16) & 0x0000ff0000ffULL;
  x = (x | x << 8) & 0x00f00f00f00fULL;
  x = (x | x << 4) & 0x0c30c30c30c3ULL;
  x = (x | x << 2) & 0x249249249249ULL;
  return x;
}

uint64_t compact_bits(uint64_t x) {
  x &= 0x249249249249ULL;
  x = (x | x >> 2) & 0x0c30c30c30c3ULL;
  x = (x | x >> 4) & 0x00f00f00f00fULL;
  x = (x | x >> 8) & 0x0000ff0000ffULL;
  x = (x | x >> 16) & 0xffffULL;
  return x;
}

// LSD radix sort of 48-bit codes, 8 bits a pass. A pass whose byte is the
// same for every code is skipped: a scan spans a few metres, so the high
// bytes rarely differ.
void radix_sort(std::vector<uint64_t>& v, std::vector<uint64_t>& tmp) {
  tmp.resize(v.size());
  for (unsigned shift = 0; shift < 48; shift += 8) {
    std::array<size_t, 257> count{};
    for (uint64_t x : v) ++count[((x >> shift) & 0xffU) + 1];
    if (std::find(count.begin() + 1, count.end(), v.size()) != count.end()) continue;
    for (size_t i = 0; i < 256; ++i) count[i + 1] += count[i];
    for (uint64_t x : v) tmp[count[(x >> shift) & 0xffU]++] = x;
    v.swap(tmp);
  }
}

void sort_unique(std::vector<uint64_t>& v, std::vector<uint64_t>& tmp) {
  radix_sort(v, tmp);
  v.erase(std::unique(v.begin(), v.end()), v.end());
}

uint64_t pack(const octomap::OcTreeKey& k) {
  return uint64_t{k[0]} | uint64_t{k[1]} << 16 | uint64_t{k[2]} << 32;
}

constexpr unsigned kRecentBits = 15;  // 256 KiB: stays in L2

}  // namespace

uint64_t morton_encode(const octomap::OcTreeKey& key) {
  return spread_bits(key[0]) | spread_bits(key[1]) << 1 | spread_bits(key[2]) << 2;
}

octomap::OcTreeKey morton_decode(uint64_t code) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(compact_bits(code)),
                            static_cast<octomap::key_type>(compact_bits(code >> 1)),
                            static_cast<octomap::key_type>(compact_bits(code >> 2)));
}

KeyUpdateBuilder::KeyUpdateBuilder(double resolution) : geometry_(resolution) {}

void KeyUpdateBuilder::add_ray(const octomap::point3d& origin, const octomap::point3d& end) {
  octomap::OcTreeKey end_key;
  if (!geometry_.coordToKeyChecked(end, end_key)) return;
  if (!geometry_.computeRayKeys(origin, end, ray_)) return;
  // Neighbouring rays share most voxels near the camera; filtering repeats
  // here keeps the list to sort a few times shorter than the raw ray length.
  for (const octomap::OcTreeKey& k : ray_) {
    const uint64_t packed = pack(k);
    uint64_t& slot = recent_[(packed * 0x9E3779B97F4A7C15ULL) >> (64 - kRecentBits)];
    if (slot == packed) continue;
    slot = packed;
    free_raw_.push_back(morton_encode(k));
  }
}

void KeyUpdateBuilder::compute(const octomap::Pointcloud& world_points,
                               const octomap::point3d& origin, double max_range, bool discretize,
                               KeyUpdate& out) {
  out.free.clear();
  out.occupied.clear();
  out.rays = 0;
  free_raw_.clear();
  octomap::OcTreeKey origin_key;
  if (!geometry_.coordToKeyChecked(origin, origin_key)) return;
  recent_.assign(size_t{1} << kRecentBits, ~uint64_t{0});

  // The endpoints (voxel centres when discretized, else the points), in the
  // arithmetic of computeUpdate() so the sets match it bit for bit.
  octomap::Pointcloud snapped;
  const octomap::Pointcloud* endpoints = &world_points;
  if (discretize) {
    std::vector<uint64_t>& codes = out.occupied;  // reused as scratch below
    codes.reserve(world_points.size());
    for (size_t i = 0; i < world_points.size(); ++i) {
      octomap::OcTreeKey k;
      if (geometry_.coordToKeyChecked(world_points[i], k)) codes.push_back(morton_encode(k));
    }
    sort_unique(codes, scratch_);
    snapped.reserve(codes.size());
    for (uint64_t c : codes) snapped.push_back(geometry_.keyToCoord(morton_decode(c)));
    codes.clear();
    endpoints = &snapped;
  }

  for (size_t i = 0; i < endpoints->size(); ++i) {
    const octomap::point3d& p = (*endpoints)[i];
    ++out.rays;
    if (max_range < 0.0 || (p - origin).norm() <= max_range) {
      octomap::OcTreeKey k;
      if (!geometry_.coordToKeyChecked(p, k)) continue;
      add_ray(origin, p);
      out.occupied.push_back(morton_encode(k));
    } else {
      const octomap::point3d direction = (p - origin).normalized();
      add_ray(origin, origin + direction * static_cast<float>(max_range));
    }
  }
  sort_unique(out.occupied, scratch_);
  sort_unique(free_raw_, scratch_);
  out.free.reserve(free_raw_.size());
  std::set_difference(free_raw_.begin(), free_raw_.end(), out.occupied.begin(), out.occupied.end(),
                      std::back_inserter(out.free));
}

void apply_key_update(octomap::OcTree& tree, const KeyUpdate& update) {
  const size_t total = update.size();
  if (total == 0) return;
  const float hit = tree.getProbHitLog();
  const float miss = tree.getProbMissLog();
  const float clamp_min = tree.getClampingThresMinLog();
  const float clamp_max = tree.getClampingThresMaxLog();

  // The two sorted lists merged into one Morton-ordered stream.
  size_t fi = 0, oi = 0;
  const auto next = [&](uint64_t& code, float& log_odds) {
    if (oi >= update.occupied.size() ||
        (fi < update.free.size() && update.free[fi] < update.occupied[oi])) {
      code = update.free[fi++];
      log_odds = miss;
    } else {
      code = update.occupied[oi++];
      log_odds = hit;
    }
  };

  uint64_t code = 0;
  float log_odds = 0.0f;
  next(code, log_odds);
  size_t done = 1;
  if (tree.getRoot() == nullptr) {
    // The root is protected: let OctoMap create it with the first key.
    tree.updateNode(morton_decode(code), log_odds, false);
    if (done == total) return;
    next(code, log_odds);
    ++done;
  }

  // path[d] is the node at depth d on the current key's path; path[0..top]
  // is valid. A node is finished (pruned, or its occupancy set from its
  // children) when the walk leaves its subtree, which in Morton order happens
  // once: after the last key below it.
  std::array<octomap::OcTreeNode*, kTreeDepth + 1> path{};
  path[0] = tree.getRoot();
  unsigned top = 0;
  const auto finish = [&](octomap::OcTreeNode* node) {
    if (!tree.nodeHasChildren(node)) return;
    if (!tree.pruneNode(node)) node->updateOccupancyChildren();
  };
  bool first = true;
  uint64_t previous = 0;
  for (;;) {
    if (!first) {
      const uint64_t diff = previous ^ code;
      const unsigned common =
          diff == 0 ? kTreeDepth : static_cast<unsigned>(__builtin_clzll(diff) - 16) / 3;
      const unsigned keep = std::min(common, top);
      while (top > keep) {
        finish(path[top]);
        --top;
      }
    }
    first = false;
    previous = code;

    const octomap::OcTreeKey key = morton_decode(code);
    unsigned depth = top;
    bool just_created = false;
    for (;;) {
      octomap::OcTreeNode* node = path[depth];
      if (depth == kTreeDepth) {
        tree.updateNodeLogOdds(node, log_odds);
        break;
      }
      if (!tree.nodeHasChildren(node) && !just_created) {
        // A pruned leaf: like updateNode(), leave it alone when the update
        // cannot change it, else split it.
        if ((log_odds >= 0.0f && node->getLogOdds() >= clamp_max) ||
            (log_odds <= 0.0f && node->getLogOdds() <= clamp_min))
          break;
        tree.expandNode(node);
      }
      const unsigned child =
          octomap::computeChildIdx(key, static_cast<int>(kTreeDepth - 1 - depth));
      just_created = !tree.nodeChildExists(node, child);
      path[depth + 1] =
          just_created ? tree.createNodeChild(node, child) : tree.getNodeChild(node, child);
      ++depth;
    }
    top = depth;
    if (done == total) break;
    next(code, log_odds);
    ++done;
  }
  for (;;) {
    finish(path[top]);
    if (top == 0) break;
    --top;
  }
}

}  // namespace rgbd::map::detail

#pragma once

// Internal to rgbd_map_core: the integration of one scan into an OcTree,
// split into a ray-casting step that reads no tree and an application step
// that writes one. Splitting lets the map cast a keyframe's rays once and
// apply the result to both of its buffers; doing it with sorted keys instead
// of OctoMap's hash sets makes both steps several times faster (see
// STACK.md's insertPointCloud costs and the map benchmark) while producing
// the identical tree (tested against insertPointCloud).

#include <cstdint>
#include <vector>

#include <octomap/OcTree.h>

namespace rgbd::map::detail {

// Morton (z-order) code of a key: bit 3*i + axis holds bit i of key[axis].
// Sorting by it lists the leaves in the octree's depth-first child order.
uint64_t morton_encode(const octomap::OcTreeKey& key);
octomap::OcTreeKey morton_decode(uint64_t code);

// What one scan changes: the voxels its rays cross (misses) and the voxels of
// its endpoints (hits). Both sorted by Morton code, unique and disjoint, like
// OctoMap's computeUpdate() sets (an endpoint wins over a ray).
struct KeyUpdate {
  std::vector<uint64_t> free;
  std::vector<uint64_t> occupied;
  size_t rays = 0;  // rays cast (after discretization)

  size_t size() const { return free.size() + occupied.size(); }
  size_t bytes() const { return (free.capacity() + occupied.capacity()) * sizeof(uint64_t); }
};

// Casts the rays of a scan. Keeps its buffers between calls; one thread at a
// time.
class KeyUpdateBuilder {
 public:
  explicit KeyUpdateBuilder(double resolution);

  // The same sets as OcTree::computeUpdate() (discretize = false) or
  // computeDiscreteUpdate() (true) for points and origin in world
  // coordinates; max_range < 0: unlimited. Points or an origin outside the
  // tree's extent are skipped (OctoMap would print a warning and, for
  // discretized points, wrap around).
  void compute(const octomap::Pointcloud& world_points, const octomap::point3d& origin,
               double max_range, bool discretize, KeyUpdate& out);

  double resolution() const { return geometry_.getResolution(); }

 private:
  void add_ray(const octomap::point3d& origin, const octomap::point3d& end);

  octomap::OcTree geometry_;  // stays empty: only its key arithmetic is used
  octomap::KeyRay ray_;
  std::vector<uint64_t> recent_;  // direct-mapped filter of ray keys just seen
  std::vector<uint64_t> free_raw_;
  std::vector<uint64_t> scratch_;
};

// Applies an update with the tree's sensor model: the result equals calling
// tree.updateNode(key, false) for every free key and updateNode(key, true) for
// every occupied key (non-lazy, so inner nodes are updated and pruned), but
// each node on the union of the paths is visited once.
void apply_key_update(octomap::OcTree& tree, const KeyUpdate& update);

}  // namespace rgbd::map::detail

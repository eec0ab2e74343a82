#pragma once

#include <cstdint>

#include <Eigen/Core>

namespace rgbd {

// One OctoMap leaf in 64 bits, shared by the map server (which packs) and the
// viewers (which unpack): the OcTree key of the leaf's minimum corner in
// bits 0-15 (x), 16-31 (y), 32-47 (z), and the leaf's depth in bits 48-52
// (16 = one voxel of the map resolution; 15 = a pruned block of 2x2x2 ...).
// Sorting packed keys orders leaves by depth, then z, y, x. The value stays
// below 2^53, so JavaScript numbers hold it exactly.
inline constexpr int kVoxelTreeDepth = 16;
inline constexpr uint32_t kVoxelKeyOrigin = 32768;  // OcTree key of coordinate 0

struct VoxelLeaf {
  uint16_t x = 0, y = 0, z = 0;  // key of the minimum corner (low bits clear)
  uint8_t depth = kVoxelTreeDepth;
};

inline uint64_t pack_voxel_key(const VoxelLeaf& leaf) {
  return uint64_t{leaf.x} | uint64_t{leaf.y} << 16 | uint64_t{leaf.z} << 32 |
         uint64_t{leaf.depth} << 48;
}

inline VoxelLeaf unpack_voxel_key(uint64_t packed) {
  VoxelLeaf leaf;
  leaf.x = static_cast<uint16_t>(packed);
  leaf.y = static_cast<uint16_t>(packed >> 16);
  leaf.z = static_cast<uint16_t>(packed >> 32);
  leaf.depth = static_cast<uint8_t>((packed >> 48) & 0x1f);
  return leaf;
}

// A packed key is valid when its depth is 1..16 and the key bits below the
// depth are clear (one canonical spelling per leaf).
inline bool voxel_key_valid(uint64_t packed) {
  if (packed >> 53) return false;
  const VoxelLeaf leaf = unpack_voxel_key(packed);
  if (leaf.depth < 1 || leaf.depth > kVoxelTreeDepth) return false;
  const uint32_t low = (1u << (kVoxelTreeDepth - leaf.depth)) - 1u;
  return ((leaf.x | leaf.y | leaf.z) & low) == 0;
}

// Edge of the leaf's cube, metres.
inline double voxel_size(const VoxelLeaf& leaf, double resolution) {
  return resolution * static_cast<double>(1u << (kVoxelTreeDepth - leaf.depth));
}

// Centre of the leaf's cube in the world frame (OcTree::keyToCoord(key, depth)).
inline Eigen::Vector3d voxel_center(const VoxelLeaf& leaf, double resolution) {
  const double half = 0.5 * voxel_size(leaf, resolution);
  auto axis = [&](uint16_t k) {
    return (static_cast<double>(k) - static_cast<double>(kVoxelKeyOrigin)) * resolution + half;
  };
  return {axis(leaf.x), axis(leaf.y), axis(leaf.z)};
}

}  // namespace rgbd

#pragma once

#include <cstdint>
#include <map>
#include <unordered_map>
#include <vector>

#include "common/types.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/graph_types.hpp"

namespace rgbd::slam {

// The tracking thread's copy of the map: features with descriptors, the
// keyframes' latest known poses (optimized, or as made until a solve has
// them) and the features each keyframe measured or anchored. The keyframe
// builder writes it, the other stages read it; back-end snapshots update it.
struct TrackingMap {
  FeatureMap features;
  std::map<KeyframeId, Pose> T_world_kf;
  std::unordered_map<KeyframeId, std::vector<FeatureId>> keyframe_features;
  uint64_t applied_version = 0;

  // Takes the optimized poses and points of a newer snapshot; false (nothing
  // changed) if it is not newer than the last applied.
  bool apply(const MapSnapshot& snapshot) {
    if (snapshot.version <= applied_version) return false;
    features.apply_snapshot(snapshot);
    for (const auto& [id, T] : snapshot.T_world_kf) T_world_kf[id] = T;
    applied_version = snapshot.version;
    return true;
  }
};

}  // namespace rgbd::slam

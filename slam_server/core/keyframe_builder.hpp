#pragma once

#include <optional>
#include <vector>

#include "common/types.hpp"
#include "slam_server/core/depth_sampler.hpp"
#include "slam_server/core/graph_types.hpp"
#include "slam_server/core/keypoints.hpp"
#include "slam_server/core/tracking_map.hpp"
#include "slam_server/core/tracks.hpp"

namespace rgbd::slam {

struct KeyframeBuilderConfig {
  int max_new_features = 500;
  int pose_edge_below_measurements = 80;  // add a VO pose-to-pose edge when fewer re-observed
  double min_new_feature_distance_m = 0.01;
};

// A new keyframe: what the back-end must add, and what the tracking map
// records of it.
struct BuiltKeyframe {
  KeyframeUpdate update;
  std::vector<FeatureId> features;  // measured or anchored by the keyframe
  int reobserved = 0;               // measurements of older features
  int new_features = 0;
};

// The keyframe builder stage: every tracked map feature with depth becomes a
// measurement, free keypoints with depth become new features (and tracks),
// and a weakly tied keyframe gets a VO pose-to-pose edge to the previous one.
// Owns the keyframe ids.
class KeyframeBuilder {
 public:
  // New features top the tracks up to target_tracks (tracker.target_tracks).
  KeyframeBuilder(KeyframeBuilderConfig config, int target_tracks);

  // The previous keyframe and the VO inliers of the frame, for the edge.
  struct Previous {
    KeyframeId id = 0;
    int vo_inliers = 0;
  };
  // A keyframe at T_world_kf from the frame's (already guided-matched)
  // keypoints; without `previous` it is the first and holds the gauge.
  // Adds the new features to map and tracks.
  BuiltKeyframe build(int64_t stamp_ns, const Pose& T_world_kf,
                      const std::optional<Previous>& previous, const FrameKeypointSet& keypoints,
                      const DepthSampler& depth, Tracks& tracks, TrackingMap& map);

 private:
  void measure_tracked_features(KeyframeId id, const Tracks& tracks, FeatureMap& features,
                                BuiltKeyframe& out) const;
  void add_new_features(KeyframeId id, const Pose& T_world_kf, const FrameKeypointSet& keypoints,
                        const DepthSampler& depth, Tracks& tracks, FeatureMap& features,
                        BuiltKeyframe& out) const;

  const KeyframeBuilderConfig config_;
  const int target_tracks_;
  KeyframeId next_id_ = 0;
};

}  // namespace rgbd::slam

#pragma once

#include <memory>
#include <random>

#include "common/camera.hpp"
#include "common/logging.hpp"
#include "common/timing.hpp"
#include "common/types.hpp"
#include "slam_server/core/depth_sampler.hpp"
#include "slam_server/core/descriptor_pose.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/frame_result.hpp"
#include "slam_server/core/keypoints.hpp"
#include "slam_server/core/pose_refinement.hpp"
#include "slam_server/core/rigid_estimation.hpp"
#include "slam_server/core/tracks.hpp"

namespace rgbd::slam {

// Finding the map again after VO and guided matching around the last pose
// both failed: a descriptor pose against every map feature, then guided
// matching at that pose.
struct RelocalizationConfig {
  bool enabled = true;
  DescriptorPoseConfig search;
  // A sharp frame that VO tracks well but the map holds by fewer features
  // than this has likely inherited a wrong pose (from a blurred frame):
  // search the whole map for it, as for a lost one. 0: never (nor without
  // relocalization).
  int reanchor_below_map_matches = 40;
};

// Where the frame is on the map. Plain inputs and outputs; the pose, the
// match counts and the failure go into the frame's FrameResult.
struct Localization {
  Pose T_world_cam = Pose::Identity();
  int map_matches = 0;     // map features kept by the last refinement
  int guided_matches = 0;  // added by guided matching
  bool relocalized = false;
  std::string failure;
};

// The map localizer stage (paper section 2.2): pose refinement against the
// feature map, guided matching of map features no track follows, and
// relocalization of a lost camera. Stateless apart from its settings; the
// tracks are the caller's.
class MapLocalizer {
 public:
  struct Config {
    PoseRefinementConfig refinement;
    GuidedMatchingConfig matching;
    RelocalizationConfig relocalization;
    RansacConfig ransac;  // cleaning of guided matches
  };
  MapLocalizer(Config config, CameraIntrinsics camera, StageTimings& timings);

  // Refines the pose in `at` on the tracked map features; tracks that
  // disagree with the map are dropped. No map matches on failure.
  // prior: a pose measurement beside the map's (the dense alignment's).
  // blurred: the frame is blurred (refinement.blurred_min_inlier_share applies).
  void refine(const FeatureMap& map, Tracks& tracks, Localization& at,
              const PosePrior* prior = nullptr, bool blurred = false) const;
  // Guided matching of untracked map features among the free keypoints;
  // matches become tracks (and take their keypoints), then the pose is
  // refined again.
  void match_untracked(const FeatureMap& map, FrameKeypointSet& keypoints,
                       const DepthSampler& depth, Tracks& tracks, Localization& at,
                       std::mt19937& rng) const;
  // After VO and the map both failed (the caller dropped every track and
  // detected the keypoints afresh): guided matching around the pose in `at`
  // (the last one), then (enabled) relocalization against the whole map.
  // Returns whether the map was found; at.T_world_cam is then its pose.
  // Searches the whole map for a pose that holds many more of its features
  // than `at` does; on success `at` and `tracks` take it.
  bool reanchor(const FeatureMap& map, FrameKeypointSet& keypoints, const DepthSampler& depth,
                uint64_t sequence, Tracks& tracks, Localization& at, std::mt19937& rng) const;
  bool recover(const FeatureMap& map, FrameKeypointSet& keypoints, const DepthSampler& depth,
               uint64_t sequence, Tracks& tracks, Localization& at, std::mt19937& rng) const;

 private:
  const Config config_;
  const CameraIntrinsics camera_;
  StageTimings& timings_;
  std::shared_ptr<spdlog::logger> log_;
};

}  // namespace rgbd::slam

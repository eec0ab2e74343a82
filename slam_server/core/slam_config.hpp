#pragma once

#include <cstdint>
#include <string>

#include "common/result.hpp"
#include "slam_server/core/backend.hpp"
#include "slam_server/core/dense_alignment.hpp"
#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/depth_sampler.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/keyframe_builder.hpp"
#include "slam_server/core/keyframe_policy.hpp"
#include "slam_server/core/loop_closer.hpp"
#include "slam_server/core/map_localizer.hpp"
#include "slam_server/core/pose_refinement.hpp"
#include "slam_server/core/rigid_estimation.hpp"
#include "slam_server/core/tracker.hpp"

namespace rgbd::slam {

// The sections of the stages before the back-end, as the YAML file has them
// (one section each; a stage takes the sections it uses).
struct FrontendConfig {
  TrackerConfig tracker;                   // Tracker
  DepthConfig depth;                       // Tracker
  RansacConfig ransac;                     // Tracker (VO), MapLocalizer, LoopCloser
  PoseRefinementConfig refinement;         // MapLocalizer
  GuidedMatchingConfig matching;           // MapLocalizer
  DenseAlignmentConfig dense;              // SlamPipeline (dense refinement)
  RelocalizationConfig relocalization;     // MapLocalizer
  KeyframeConfig keyframes;                // KeyframePolicy
  BlurGatingConfig blur_gating;            // KeyframePolicy
  KeyframeBuilderConfig keyframe_builder;  // KeyframeBuilder
  LoopClosureConfig loop_closure;          // LoopCloser
  DepthNoiseConfig noise;                  // = backend.depth_noise
  uint32_t seed = 42;
};

// Every setting of the SLAM core, one struct per component, with defaults
// that serve all sequences (no per-sequence tuning).
struct SlamConfig {
  FrontendConfig frontend;
  BackendConfig backend;

  // Reads a YAML file (empty path: defaults), validates ranges and rejects
  // unknown keys; every problem is listed in the error.
  static Result<SlamConfig> load(const std::string& path);
  static Result<SlamConfig> from_yaml(const YAML::Node& root);
  // The effective configuration as YAML, for the start-up log.
  std::string to_yaml() const;
};

}  // namespace rgbd::slam

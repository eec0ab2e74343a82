#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "common/camera.hpp"
#include "common/timing.hpp"
#include "common/types.hpp"
#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/depth_sampler.hpp"
#include "slam_server/core/keypoints.hpp"
#include "slam_server/core/rigid_estimation.hpp"
#include "slam_server/core/tracks.hpp"

namespace rgbd::slam {

struct TrackerConfig {
  int orb_features = 1000;  // strongest ORB keypoints detected per keyframe
  float orb_scale_factor = 1.2f;
  int orb_levels = 8;
  int orb_fast_threshold = 20;
  int lk_window_px = 15;
  int lk_levels = 3;
  int lk_iterations = 30;
  double lk_epsilon = 0.01;
  double max_forward_backward_px = 0.0;  // > 0: forward-backward LK check (doubles LK cost)
  int min_tracks = 150;                  // fewer surviving tracks force re-detection (a keyframe)
  int target_tracks = 400;               // a keyframe tops the tracks up to this many
  double min_keypoint_distance_px = 3.0;
  double image_border_px = 8.0;
};

// A frame as the tracker prepared it: grey image, LK pyramid, and the motion
// that carries its depth to the colour time.
struct PreparedFrame {
  cv::Mat gray;
  std::vector<cv::Mat> pyramid;
  Pose T_color_depth = Pose::Identity();
};

// Frame-to-frame motion from the tracks (paper section 2.2, VO).
struct VoEstimate {
  bool ok = false;
  Pose T_previous_current = Pose::Identity();  // maps current camera points into the previous
  int tracks = 0;                              // after Lucas-Kanade
  int inliers = 0;
  std::string failure;  // why RANSAC refused, when !ok
};

// The tracker stage: Lucas-Kanade tracks seeded by ORB, their depth, and the
// preemptive-RANSAC VO between consecutive frames, with a constant-velocity
// motion model. Owns the previous image and the motion; the tracks are the
// caller's (they travel through the other stages).
class Tracker {
 public:
  struct Config {
    TrackerConfig tracker;
    DepthConfig depth;
    RansacConfig ransac;
    DepthNoiseConfig noise;
  };
  Tracker(Config config, CameraIntrinsics camera, StageTimings& timings);

  PreparedFrame prepare(const RgbdFrame& frame) const;
  // Depth of this frame at its colour time.
  DepthSampler depth(const PreparedFrame& prepared) const;
  // ORB over the whole image; keypoints on existing tracks are not free.
  FrameKeypointSet detect(const RgbdFrame& frame, const PreparedFrame& prepared,
                          const Tracks& tracks) const;

  // Moves the tracks into this frame (LK from the previous image, seeded with
  // the predicted motion), measures their depth and estimates the VO motion;
  // tracks against the consensus are dropped. rng: the tracking thread's.
  VoEstimate track(const RgbdFrame& frame, const PreparedFrame& prepared, Tracks& tracks,
                   std::mt19937& rng);

  // The constant-velocity prediction: the last frame-to-frame motion.
  const Pose& predicted_motion() const { return T_previous_motion_; }
  // Ends a frame: its image becomes the previous one; motion (identity when
  // the frame said nothing about it) the prediction for the next.
  void end_frame(PreparedFrame prepared, int64_t stamp_ns, const Pose& motion);

  const Config& config() const { return config_; }

 private:
  Pose depth_to_color_motion(const RgbdFrame& frame) const;
  void track_features(const std::vector<cv::Mat>& pyramid, Tracks& tracks) const;
  void measure_depth(const RgbdFrame& frame, const DepthSampler& depth, Tracks& tracks) const;

  const Config config_;
  const CameraIntrinsics camera_;
  StageTimings& timings_;
  cv::Ptr<cv::ORB> orb_;

  std::vector<cv::Mat> previous_pyramid_;
  int64_t previous_stamp_ns_ = 0;
  Pose T_previous_motion_ = Pose::Identity();  // last frame-to-frame motion, for prediction
};

}  // namespace rgbd::slam

#pragma once

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/camera.hpp"
#include "common/result.hpp"
#include "common/types.hpp"
#include "slam_server/core/depth_noise_model.hpp"

namespace rgbd::slam {

// Dense refinement of a frame's pose against its reference keyframe: the
// photometric error of the keyframe's textured pixels and the geometric
// error of their depth, on an image pyramid, by Gauss-Newton with robust
// weights whose scales are estimated from the residuals of each iteration
// (no noise constant tuned on a sequence). Started from the feature pose.
struct DenseAlignmentConfig {
  bool enabled = true;
  int finest_level = 1;            // 0: full resolution, 1: half, ...
  int levels = 3;                  // aligned coarse to fine, down to finest_level
  int max_iterations = 10;         // Gauss-Newton steps per level
  double min_gradient = 8.0;       // grey levels per pixel: a pixel with less says little
  int max_points = 4000;           // reference pixels per level (a regular subsample above it)
  bool geometric = true;           // the depth residual beside the photometric one
  double max_depth_m = 4.0;        // farther depth is too noisy for the geometric term
  double min_valid_share = 0.3;    // of the reference pixels visible with valid data
  double max_correction_m = 0.03;  // a larger move away from the feature pose is refused
  double max_correction_deg = 2.0;
  // > 0: the dense pose is a prior of the map refinement with its
  // Gauss-Newton information times this (pixel residuals are correlated, so
  // the raw information is overconfident); 0: the dense pose replaces it.
  double information_scale = 1.0;
  // > 0: a new keyframe's dense pose against the previous one is also a
  // pose edge of the graph, its information times this; 0: no edge.
  double keyframe_edge_scale = 1.0;
  // The edge is made only when the dense and the feature pose agree this well.
  double keyframe_edge_max_disagreement_m = 0.01;
  double keyframe_edge_max_disagreement_deg = 0.3;
};

// One level of a frame's pyramid, undistorted, with the level's pinhole:
// grey (float) and depth (metres, NaN where unknown), each with its image
// gradient, interleaved as (value, d/dx, d/dy) so that one bilinear fetch
// gives all three.
struct DenseLevel {
  cv::Mat gray_samples, depth_samples;  // CV_32FC3
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

// A frame prepared for dense alignment.
struct DenseFrame {
  std::vector<DenseLevel> levels;  // index = level - finest_level
  // Maps the colour camera at the colour time into the depth camera at the
  // depth time (the Kinect's streams are not synchronous).
  Pose T_depth_color = Pose::Identity();
};

// The keyframe side: per level, points (colour camera, colour time) with
// their intensity.
struct DenseReference {
  struct Point {
    Eigen::Vector3f p;
    float intensity = 0.f;
  };
  std::vector<std::vector<Point>> levels;
};

struct DenseResult {
  Pose T_cur_ref = Pose::Identity();        // maps reference points into the current camera
  Matrix6d information = Matrix6d::Zero();  // of the pose, tangent (translation, rotation)
  int points = 0;                           // finest level, with valid data at the end
  int iterations = 0;                       // all levels
  double photometric_sigma = 0.0;           // grey levels, robust scale of the last step
  double depth_sigma_at_1m = 0.0;           // m; depth residual scale / z^2
};

class DenseAligner {
 public:
  DenseAligner(DenseAlignmentConfig config, const CameraIntrinsics& camera);

  // The undistorted pyramid of one frame. T_color_depth: as the tracker's
  // PreparedFrame has it.
  DenseFrame prepare(const cv::Mat& gray, const cv::Mat& depth_raw, double depth_units_per_metre,
                     const Pose& T_color_depth) const;
  // A keyframe's reference points from its prepared frame.
  DenseReference reference(const DenseFrame& frame) const;
  // Aligns current to reference from the guess; refused (with the reason)
  // when too little is visible or the result moves beyond the correction
  // limits.
  Result<DenseResult> align(const DenseReference& reference, const DenseFrame& current,
                            const Pose& T_cur_ref_guess) const;

  const DenseAlignmentConfig& config() const { return config_; }

 private:
  struct LevelStep;
  void accumulate(const std::vector<DenseReference::Point>& points, const DenseLevel& level,
                  const Pose& T_depth_color, const Pose& T_cur_ref, LevelStep& step) const;

  const DenseAlignmentConfig config_;
  CameraIntrinsics finest_;  // pinhole of the finest level
  cv::Mat map_x_, map_y_;    // finest level pixel -> distorted full-resolution pixel
};

}  // namespace rgbd::slam

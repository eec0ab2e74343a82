#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/camera.hpp"
#include "common/types.hpp"
#include "slam_server/core/depth_noise_model.hpp"

namespace rgbd::slam {

struct DepthConfig {
  double min_m = 0.1;
  double max_m = 6.0;
  double max_edge_jump = 0.03;  // relative depth jump in the 3x3 neighbourhood that marks an edge
  // Colour and depth of a Kinect are not taken at the same time (TUM: up to
  // 17 ms apart); move each depth value to the colour time with the current
  // motion estimate.
  bool compensate_time_offset = true;
};

// 3-D points and their information matrices from a frame's registered depth,
// at the colour image's time. Stateless; one per frame is cheap.
class DepthSampler {
 public:
  // T_color_depth maps points of the depth camera at the depth time into the
  // colour camera at the colour time (identity without compensation).
  DepthSampler(const CameraIntrinsics& camera, const DepthConfig& config,
               const DepthNoiseConfig& noise, const Pose& T_color_depth = Pose::Identity());

  // The point behind distorted pixel px (undistorted position px_undistorted)
  // of frame; false without valid depth there or on a depth edge.
  bool point_at(const RgbdFrame& frame, const cv::Point2f& px, const cv::Point2f& px_undistorted,
                Eigen::Vector3d* p_cam) const;
  // The information matrix of a point at depth z seen at px_undistorted
  // (identity where the noise model has none).
  Eigen::Matrix3d information_at(const cv::Point2f& px_undistorted, double z) const;

 private:
  bool depth_at(const cv::Mat& depth, double units_per_metre, const cv::Point2f& px,
                double* z) const;

  const CameraIntrinsics& camera_;
  const DepthConfig& config_;
  const DepthNoiseConfig& noise_;
  Pose T_color_depth_;
};

}  // namespace rgbd::slam

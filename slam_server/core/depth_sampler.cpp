#include "slam_server/core/depth_sampler.hpp"

#include <cmath>
#include <cstdlib>

namespace rgbd::slam {

DepthSampler::DepthSampler(const CameraIntrinsics& camera, const DepthConfig& config,
                           const DepthNoiseConfig& noise, const Pose& T_color_depth)
    : camera_(camera), config_(config), noise_(noise), T_color_depth_(T_color_depth) {}

bool DepthSampler::depth_at(const cv::Mat& depth, double units_per_metre, const cv::Point2f& px,
                            double* z) const {
  const int u = static_cast<int>(std::lround(px.x));
  const int v = static_cast<int>(std::lround(px.y));
  if (u < 1 || v < 1 || u >= depth.cols - 1 || v >= depth.rows - 1) return false;
  const uint16_t raw = depth.at<uint16_t>(v, u);
  if (raw == 0) return false;
  const double d = raw / units_per_metre;
  if (d < config_.min_m || d > config_.max_m) return false;
  // A point on a depth edge mixes foreground and background: skip it.
  const double max_jump = config_.max_edge_jump * d;
  for (int dv = -1; dv <= 1; ++dv) {
    const uint16_t* row = depth.ptr<uint16_t>(v + dv);
    for (int du = -1; du <= 1; ++du) {
      const uint16_t n = row[u + du];
      if (n == 0 || std::abs(n / units_per_metre - d) > max_jump) return false;
    }
  }
  *z = d;
  return true;
}

bool DepthSampler::point_at(const RgbdFrame& frame, const cv::Point2f& px,
                            const cv::Point2f& px_undistorted, Eigen::Vector3d* p_cam) const {
  double z = 0.0;
  if (!depth_at(frame.depth, frame.depth_units_per_metre, px, &z)) return false;
  // Only the depth moves: the pixel is the colour image's, already at the
  // colour time.
  const Eigen::Vector3d p_depth_time = camera_.backproject(px_undistorted.x, px_undistorted.y, z);
  const double z_color_time = (T_color_depth_ * p_depth_time).z();
  if (z_color_time < config_.min_m) return false;
  *p_cam = camera_.backproject(px_undistorted.x, px_undistorted.y, z_color_time);
  return true;
}

Eigen::Matrix3d DepthSampler::information_at(const cv::Point2f& px_undistorted, double z) const {
  auto info = point_information(camera_, px_undistorted.x, px_undistorted.y, z, noise_);
  return info ? *info : Eigen::Matrix3d::Identity();
}

}  // namespace rgbd::slam

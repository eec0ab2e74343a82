#pragma once

// Plain data for the stage tests: a cloud of world points with random ORB
// descriptors, seen by a pinhole camera; no images.
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "common/camera.hpp"
#include "common/types.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/keypoints.hpp"

namespace rgbd::slam::testing {

inline CameraIntrinsics test_camera() {
  CameraIntrinsics c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 525.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

inline Pose pose(double x, double y, double z, double yaw_rad) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

// Points 1.5-3 m in front of the identity camera, spread over the image.
inline std::vector<Eigen::Vector3d> world_points(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.8, 0.8), z(1.5, 3.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) {
    const double depth = z(rng);
    points.emplace_back(u(rng) * depth * 0.55, u(rng) * depth * 0.4, depth);
  }
  return points;
}

inline cv::Mat random_descriptors(int n, uint32_t seed) {
  cv::Mat d(n, 32, CV_8U);
  cv::RNG rng(seed);
  rng.fill(d, cv::RNG::UNIFORM, 0, 256);
  return d;
}

// The keypoints a camera at T_world_cam sees of the points, with their
// descriptors (row i of descriptors belongs to point i), all free.
inline FrameKeypointSet observe(const std::vector<Eigen::Vector3d>& points,
                                const cv::Mat& descriptors, const Pose& T_world_cam,
                                const CameraIntrinsics& camera) {
  FrameKeypointSet k;
  const Pose T_cam_world = T_world_cam.inverse();
  std::vector<int> rows;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d p = T_cam_world * points[i];
    if (p.z() < 0.2) continue;
    const Eigen::Vector2d px = camera.project(p);
    if (px.x() < 10 || px.y() < 10 || px.x() > camera.width - 10 || px.y() > camera.height - 10)
      continue;
    cv::KeyPoint kp(static_cast<float>(px.x()), static_cast<float>(px.y()), 31.0f);
    kp.response = static_cast<float>(1000 - i);
    k.keypoints.push_back(kp);
    k.prepared.px_undistorted.push_back(kp.pt);
    k.prepared.octave.push_back(0);
    k.prepared.p_cam.push_back(p);
    k.prepared.has_depth.push_back(true);
    rows.push_back(static_cast<int>(i));
  }
  k.prepared.descriptors = cv::Mat(static_cast<int>(rows.size()), 32, CV_8U);
  for (size_t r = 0; r < rows.size(); ++r)
    descriptors.row(rows[r]).copyTo(k.prepared.descriptors.row(static_cast<int>(r)));
  k.free.assign(rows.size(), true);
  return k;
}

}  // namespace rgbd::slam::testing

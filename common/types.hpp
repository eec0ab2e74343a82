#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace rgbd {

// Rigid transform; T_a_b maps points of frame b into frame a.
using Pose = Eigen::Isometry3d;

// One RGB-D frame as a source delivers it, after decoding.
struct RgbdFrame {
  uint64_t sequence = 0;                  // position in the stream, 0-based, gap-free at the source
  int64_t stamp_ns = 0;                   // capture time of the colour image
  int64_t depth_stamp_ns = 0;             // capture time of the depth image paired with it
  cv::Mat color;                          // CV_8UC3, BGR, registered with depth
  cv::Mat depth;                          // CV_16UC1 raw sensor units, 0 = no measurement
  double depth_units_per_metre = 5000.0;  // raw depth value of 1 m
  float sharpness = 0.0f;                 // focus score (common/sharpness.hpp); 0 = not computed
  // The accelerometer's specific force at the colour image's time, in the
  // colour camera's axes (m/s^2; at rest it points up), when the source has one.
  std::optional<Eigen::Vector3d> specific_force_cam;
};

// A camera pose at a time, in the TUM convention (camera in world).
struct StampedPose {
  int64_t stamp_ns = 0;
  Pose T_world_cam = Pose::Identity();
};

using Trajectory = std::vector<StampedPose>;

}  // namespace rgbd

#include "slam_server/core/frame_result.hpp"

#include <cmath>

namespace rgbd::slam {

const char* to_string(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kInitialized:
      return "initialized";
    case TrackingStatus::kTracking:
      return "tracking";
    case TrackingStatus::kVoOnly:
      return "vo_only";
    case TrackingStatus::kMapOnly:
      return "map_only";
    case TrackingStatus::kLost:
      return "lost";
  }
  return "unknown";
}

Pose orthonormalized(const Pose& T) {
  Pose out = T;
  out.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  return out;
}

double rotation_deg(const Pose& T) {
  return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI;
}

}  // namespace rgbd::slam

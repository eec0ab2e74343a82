#include "slam_server/core/map_frame.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace rgbd::slam {

namespace {

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

}  // namespace

Pose map_from_up(const Pose& T_base_camera, const Eigen::Vector3d& up_world) {
  const Pose T_world_base = T_base_camera.inverse();  // the first camera frame is the world
  const Eigen::Vector3d z = up_world.normalized();
  Eigen::Vector3d heading = T_world_base.linear().col(0);
  Eigen::Vector3d x = heading - heading.dot(z) * z;
  // Looking straight along up: the base's y gives the heading instead.
  if (x.norm() < 1e-6) x = T_world_base.linear().col(1).cross(z);
  x.normalize();
  Eigen::Matrix3d R_world_map;
  R_world_map.col(0) = x;
  R_world_map.col(1) = z.cross(x);
  R_world_map.col(2) = z;
  Pose T_world_map = Pose::Identity();
  T_world_map.linear() = R_world_map;
  T_world_map.translation() = T_world_base.translation();
  return T_world_map.inverse();
}

MapFrame::MapFrame(RobotDescription robot)
    : robot_(std::move(robot)),
      T_map_world_(robot_.T_base_camera),
      source_(robot_.gravity_from_mounting ? Source::kMounting : Source::kNone),
      disagreement_deg_(std::numeric_limits<double>::quiet_NaN()) {}

const char* MapFrame::gravity_source() const {
  switch (source_) {
    case Source::kAccelerometer:
      return "accelerometer";
    case Source::kMounting:
      return "mounting";
    case Source::kNone:
      break;
  }
  return "none";
}

Status MapFrame::observe(int64_t stamp_ns, const Pose& T_world_cam,
                         const std::optional<Eigen::Vector3d>& specific_force_cam) {
  if (settled_) return Status::success();
  if (!first_stamp_ns_) first_stamp_ns_ = stamp_ns;
  if (1e-9 * static_cast<double>(stamp_ns - *first_stamp_ns_) > robot_.gravity_settle_s) {
    settled_ = true;
    return Status::success();
  }
  const Eigen::Matrix3d& R_world_cam = T_world_cam.linear();
  const Eigen::Vector3d base_up_cam = robot_.T_base_camera.linear().transpose().col(2);
  mounting_up_sum_ += R_world_cam * base_up_cam;
  if (specific_force_cam && specific_force_cam->allFinite() && specific_force_cam->norm() > 1.0) {
    const Eigen::Vector3d candidate =
        accel_up_sum_ + R_world_cam * specific_force_cam->normalized();
    if (robot_.gravity_from_mounting) {
      const double disagreement = angle_deg(candidate, mounting_up_sum_);
      if (disagreement > robot_.max_gravity_disagreement_deg) {
        std::ostringstream reason;
        reason.precision(3);
        reason << "the accelerometer's up is " << disagreement
               << " deg from the mounting's (robot '" << robot_.name << "' allows "
               << robot_.max_gravity_disagreement_deg
               << " deg): the mounting or the accelerometer's axes are wrong";
        return Status::failure(reason.str());
      }
      disagreement_deg_ = disagreement;
    }
    accel_up_sum_ = candidate;
    source_ = Source::kAccelerometer;
  }
  if (source_ == Source::kAccelerometer)
    update(accel_up_sum_);
  else if (source_ == Source::kMounting)
    update(mounting_up_sum_);
  return Status::success();
}

void MapFrame::update(const Eigen::Vector3d& up_world) {
  const Pose next = map_from_up(robot_.T_base_camera, up_world);
  if (next.isApprox(T_map_world_, 1e-12)) return;
  T_map_world_ = next;
  ++version_;
}

}  // namespace rgbd::slam

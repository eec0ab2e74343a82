#pragma once

// The map frame planners use: z up against gravity, origin at the base's
// ground point at the start, x along the base's heading. The SLAM core keeps
// its own world (the first camera frame); this stage estimates T_map_world
// from the robot description and, where the source has one, the
// accelerometer, and every pose leaves the server through it. Up is averaged
// over the first settle seconds (a walking base is level only on average;
// an accelerometer is noisy and feels the motion), then frozen.

#include <cstdint>
#include <optional>
#include <string>

#include "common/result.hpp"
#include "common/robot_description.hpp"
#include "common/types.hpp"

namespace rgbd::slam {

class MapFrame {
 public:
  explicit MapFrame(RobotDescription robot);

  // Every tracked frame, in order: its pose in the SLAM world and the
  // accelerometer's specific force in the camera's axes (m/s^2; at rest it
  // points up), when the source has one. Fails when the accelerometer's up
  // disagrees with the mounting's by more than the description allows; the
  // frame then leaves T_map_world as it was.
  Status observe(int64_t stamp_ns, const Pose& T_world_cam,
                 const std::optional<Eigen::Vector3d>& specific_force_cam);

  const Pose& T_map_world() const { return T_map_world_; }
  Pose T_map_camera(const Pose& T_world_cam) const { return T_map_world_ * T_world_cam; }
  Pose T_map_base(const Pose& T_world_cam) const {
    return T_map_world_ * T_world_cam * robot_.T_base_camera.inverse();
  }
  const RobotDescription& robot() const { return robot_; }

  // z of the map is up (from the mounting or an accelerometer).
  bool gravity_aligned() const { return source_ != Source::kNone; }
  // Up is frozen (the settle time has passed).
  bool settled() const { return settled_; }
  // Increments whenever T_map_world changes: what was published in the
  // frame before needs re-publishing.
  uint64_t version() const { return version_; }
  // "accelerometer", "mounting" or "none".
  const char* gravity_source() const;
  // Degrees between the accelerometer's and the mounting's up (NaN unless
  // both are known).
  double disagreement_deg() const { return disagreement_deg_; }

 private:
  enum class Source { kNone, kMounting, kAccelerometer };
  void update(const Eigen::Vector3d& up_world);

  RobotDescription robot_;
  Pose T_map_world_;
  Source source_ = Source::kNone;
  std::optional<int64_t> first_stamp_ns_;
  bool settled_ = false;
  uint64_t version_ = 0;
  Eigen::Vector3d mounting_up_sum_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_up_sum_ = Eigen::Vector3d::Zero();
  double disagreement_deg_ = 0.0;
};

// T_map_world for a map whose up is up_world (a unit vector in the SLAM
// world), the base at the start given by the mounting (the first camera
// frame is the world): z along up, x along the base's heading made
// horizontal, origin at the base's ground point.
Pose map_from_up(const Pose& T_base_camera, const Eigen::Vector3d& up_world);

}  // namespace rgbd::slam

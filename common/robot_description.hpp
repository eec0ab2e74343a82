#pragma once

// Where the camera sits on the robot, and what the robot says about gravity:
// the robot description (a YAML file, robot.yaml beside a recording or given
// by --robot). Frames: `map` (z up against gravity, origin at the base's
// ground point at the start, x along the base's heading), `base` (the
// robot's base: x forward, y left, z up, origin on the ground) and `camera`
// (the colour camera's optical frame: x right, y down, z forward).

#include <optional>
#include <string>

#include <yaml-cpp/yaml.h>

#include "common/result.hpp"
#include "common/types.hpp"

namespace rgbd {

struct RobotDescription {
  std::string name = "handheld";
  std::string map_frame = "map";
  std::string base_frame = "base";
  std::string camera_frame = "camera";
  // The camera's optical frame in the base frame. A hand-held camera is its
  // own base: identity.
  Pose T_base_camera = Pose::Identity();
  // The base stands level (on average, while the map frame settles), so the
  // mounting says where up is. False for a hand-held camera: without an
  // accelerometer its map frame is the first camera frame, z not up.
  bool gravity_from_mounting = false;
  // Seconds from the first frame over which up is averaged (the gait's
  // pitch and roll, the accelerometer's noise), then frozen.
  double gravity_settle_s = 3.0;
  // An accelerometer whose up is further than this from the mounting's is
  // refused: one of the two is wrong.
  double max_gravity_disagreement_deg = 10.0;

  // Reads and validates a description; the reasons name the keys.
  static Result<RobotDescription> from_yaml(const YAML::Node& root);
  static Result<RobotDescription> load(const std::string& path);
  std::string to_yaml() const;
};

// The description's file name inside a dataset folder.
inline constexpr const char* kRobotDescriptionFile = "robot.yaml";

// folder/robot.yaml loaded when it exists; nothing when it does not; the
// reason when it exists and is bad.
Result<std::optional<RobotDescription>> find_robot_description(const std::string& folder);

// The description of the walking robot of the paper (Messor II): the camera
// 0.40 m above the ground on the base's vertical axis, looking ahead tilted
// down by tilt_down_deg, the base level.
RobotDescription walking_robot_description(double height_m, double tilt_down_deg);

// Checks that m is a rotation (orthonormal within 1e-4, determinant +1) and
// returns it re-orthonormalized; the reason otherwise.
Result<Eigen::Matrix3d> checked_rotation(const Eigen::Matrix3d& m);

}  // namespace rgbd

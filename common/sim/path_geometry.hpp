#pragma once
// Internal to the simulator (rgbd_sim): the geometry the camera paths share.

#include <Eigen/Core>

#include "common/types.hpp"

namespace rgbd::sim {

// Camera-in-world attitude looking along forward with the world z axis up.
Eigen::Matrix3d look_along(const Eigen::Vector3d& forward);

// A point of the walking lap at arc length s (any s: laps repeat): position
// on the ground plane and heading (rad, about world z, 0 = along +x).
struct LapPoint {
  Eigen::Vector2d xy;
  double heading = 0.0;
};
LapPoint lap_point(double s);

// The camera on its mast, tilted down, in the trunk frame (x forward, y
// left, z up; origin at the trunk's centre).
Pose camera_on_mast();

}  // namespace rgbd::sim

#pragma once
// Internal to the simulator (rgbd_sim): the blur of a walking frame.

#include "common/camera.hpp"
#include "common/result.hpp"
#include "common/sim/camera_path.hpp"
#include "common/sim/synthetic_scene.hpp"
#include "common/types.hpp"

namespace rgbd::sim {

// The camera's motion over the exposure of the frame at t_s (centred on it).
Pose exposure_motion(const CameraPath& path, double t_s);

// The blur of a walking frame: the RMS image motion over the exposure,
// measured on a 16 x 12 view rendered at the frame's pose (the grid
// image_motion_length samples, so nothing else is cast) and scaled back to
// the camera's pixels.
Result<double> exposure_motion_px(const SyntheticScene& scene, const CameraIntrinsics& camera,
                                  const CameraPath& path, double t_s);

}  // namespace rgbd::sim

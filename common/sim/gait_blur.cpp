// The gait blur of the walking scenes: the image motion over a frame's
// exposure.
#include "common/sim/gait_blur.hpp"

#include <algorithm>
#include <cmath>

#include "common/sim/sensor_effects.hpp"

namespace rgbd::sim {

Pose exposure_motion(const CameraPath& path, double t_s) {
  return path.pose_at(t_s - 0.5 * kWalkExposureS).inverse() *
         path.pose_at(t_s + 0.5 * kWalkExposureS);
}

Result<double> exposure_motion_px(const SyntheticScene& scene, const CameraIntrinsics& camera,
                                  const CameraPath& path, double t_s) {
  CameraIntrinsics probe = camera;
  const double scale = camera.width / 16.0;
  probe.width = 16;
  probe.height = std::max(1, static_cast<int>(std::lround(camera.height / scale)));
  probe.fx = camera.fx / scale;
  probe.fy = camera.fy / scale;
  probe.cx = (camera.cx + 0.5) / scale - 0.5;
  probe.cy = (camera.cy + 0.5) / scale - 0.5;
  RenderOptions options;
  options.edge_subsamples = 1;
  auto view = scene.render(probe, path.pose_at(t_s), options);
  if (!view) return Result<double>::failure(view.error());
  return scale * image_motion_length(probe, view->depth, camera.depth_units_per_metre,
                                     exposure_motion(path, t_s));
}

}  // namespace rgbd::sim

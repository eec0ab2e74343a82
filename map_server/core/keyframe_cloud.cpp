#include "map_server/core/keyframe_cloud.hpp"

#include <cmath>
#include <string>

namespace rgbd::map {

namespace {

// Normalised ray directions (x/z, y/z) of the sampled pixels of one camera,
// row-major over the sampling grid.
struct RayTable {
  CameraIntrinsics camera;
  int step = 0;
  bool undistort = false;
  std::vector<Eigen::Vector2f> rays;

  bool matches(const CameraIntrinsics& c, int s, bool u) const {
    return step == s && undistort == u && camera.width == c.width && camera.height == c.height &&
           camera.fx == c.fx && camera.fy == c.fy && camera.cx == c.cx && camera.cy == c.cy &&
           camera.distortion == c.distortion;
  }
};

const RayTable& ray_table(const CameraIntrinsics& camera, int step, bool undistort) {
  // Undistorting 20-80 k pixels costs a few ms; keyframes of one camera
  // share the table, and a thread-local copy needs no lock.
  thread_local RayTable table;
  if (table.matches(camera, step, undistort) && !table.rays.empty()) return table;
  table.camera = camera;
  table.step = step;
  table.undistort = undistort;
  table.rays.clear();
  std::vector<cv::Point2f> pixels;
  for (int v = 0; v < camera.height; v += step)
    for (int u = 0; u < camera.width; u += step)
      pixels.emplace_back(static_cast<float>(u), static_cast<float>(v));
  if (undistort && camera.has_distortion()) pixels = undistort_pixels(camera, pixels);
  table.rays.reserve(pixels.size());
  for (const cv::Point2f& p : pixels)
    table.rays.emplace_back(static_cast<float>((p.x - camera.cx) / camera.fx),
                            static_cast<float>((p.y - camera.cy) / camera.fy));
  return table;
}

}  // namespace

Result<KeyframeCloud> make_keyframe_cloud(const RgbdFrame& frame, const CameraIntrinsics& camera,
                                          const MapConfig::Sensor& options) {
  using R = Result<KeyframeCloud>;
  const std::string which = "frame " + std::to_string(frame.sequence) + ": ";
  if (Status valid = camera.validate(); !valid) return R::failure(which + valid.error());
  if (frame.depth.type() != CV_16UC1 || frame.depth.cols != camera.width ||
      frame.depth.rows != camera.height)
    return R::failure(which + "depth is not a " + std::to_string(camera.width) + "x" +
                      std::to_string(camera.height) + " 16-bit image");
  if (!(std::isfinite(frame.depth_units_per_metre) && frame.depth_units_per_metre > 0.0))
    return R::failure(which + "depth_units_per_metre must be finite and > 0");
  if (options.pixel_step < 1) return R::failure(which + "pixel_step must be >= 1");
  if (options.color && (frame.color.type() != CV_8UC3 || frame.color.size() != frame.depth.size()))
    return R::failure(which + "colour is not a BGR image of the depth's size");

  const RayTable& table = ray_table(camera, options.pixel_step, options.undistort);
  const float metres_per_unit = static_cast<float>(1.0 / frame.depth_units_per_metre);
  const float min_range = static_cast<float>(options.min_range_m);
  const float max_range = static_cast<float>(options.max_range_m);
  KeyframeCloud cloud;
  cloud.points.reserve(table.rays.size());
  if (options.color) cloud.colors.reserve(table.rays.size());
  size_t i = 0;
  for (int v = 0; v < camera.height; v += options.pixel_step) {
    const uint16_t* depth_row = frame.depth.ptr<uint16_t>(v);
    const cv::Vec3b* color_row = options.color ? frame.color.ptr<cv::Vec3b>(v) : nullptr;
    for (int u = 0; u < camera.width; u += options.pixel_step, ++i) {
      const uint16_t raw = depth_row[u];
      if (raw == 0) continue;
      const float z = static_cast<float>(raw) * metres_per_unit;
      const Eigen::Vector2f& ray = table.rays[i];
      const Eigen::Vector3f p(ray.x() * z, ray.y() * z, z);
      const float range = p.norm();
      if (range < min_range) continue;
      if (range > max_range) {
        if (!options.clear_beyond_max_range) continue;
        ++cloud.beyond_max_range;
      }
      cloud.points.push_back(p);
      if (color_row) {
        const cv::Vec3b& bgr = color_row[u];
        cloud.colors.push_back({bgr[2], bgr[1], bgr[0]});
      }
    }
  }
  return cloud;
}

Result<KeyframeCloud> make_keyframe_cloud(const codec::EncodedFrame& frame,
                                          const MapConfig::Sensor& options) {
  auto decoded = codec::decode_frame(frame);
  if (!decoded) return Result<KeyframeCloud>::failure(decoded.error());
  return make_keyframe_cloud(*decoded, frame.camera, options);
}

}  // namespace rgbd::map

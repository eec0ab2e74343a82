#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/camera.hpp"
#include "common/codecs/encoded_frame.hpp"
#include "common/result.hpp"
#include "common/types.hpp"
#include "map_server/core/map_config.hpp"

namespace rgbd::map {

// The subsampled depth of one keyframe as points in its camera frame (x
// right, y down, z forward, metres). The map keeps it so that the keyframe
// can be integrated again at a new pose.
struct KeyframeCloud {
  std::vector<Eigen::Vector3f> points;
  // RGB of each point, parallel to points, when colour was asked for; else empty.
  std::vector<std::array<uint8_t, 3>> colors;
  // How many of the points lie beyond max_range_m (they only clear free space).
  size_t beyond_max_range = 0;

  size_t bytes() const {
    return points.capacity() * sizeof(Eigen::Vector3f) + colors.capacity() * 3;
  }
};

// Back-projects every options.pixel_step-th pixel of each options.pixel_step-th
// row whose depth is non-zero and whose ray length lies in [min_range_m,
// max_range_m] (beyond max_range_m too when clear_beyond_max_range).
// Depth is the sensor's z in raw units (frame.depth_units_per_metre per
// metre) at the pixel as the sensor delivered it: with options.undistort the
// ray goes through the camera model's undistorted pixel (OpenCV's
// radial-tangential model, table cached per thread and camera), otherwise
// through the raw pixel with the pinhole model. Fails on images that do not
// match the camera, with the reason. Any thread.
Result<KeyframeCloud> make_keyframe_cloud(const RgbdFrame& frame, const CameraIntrinsics& camera,
                                          const MapConfig::Sensor& options);

// Decodes the agent's compressed frame (codec::decode_frame: untrusted bytes,
// checked) and back-projects it as above; the reason on failure. Any thread.
Result<KeyframeCloud> make_keyframe_cloud(const codec::EncodedFrame& frame,
                                          const MapConfig::Sensor& options);

}  // namespace rgbd::map

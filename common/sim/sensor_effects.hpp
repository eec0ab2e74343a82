#pragma once

#include <cstdint>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/camera.hpp"
#include "common/types.hpp"

namespace rgbd {

// The sensor effects of the synthetic frames: depth noise, the image motion
// a camera motion causes, and motion blur.

// Adds Gaussian depth noise with sigma(z) = sigma_at_1m * z^2 (metres) to a
// CV_16UC1 depth image in place; 0 pixels stay 0. Deterministic from seed.
void add_depth_noise(cv::Mat& depth, double depth_units_per_metre, double sigma_at_1m,
                     uint64_t seed);

// Dominant direction (unit, pixels) of the image motion between the previous
// and this frame, from the depth of this frame and the motion T_prev_cur.
// Returns (1, 0) when the image barely moves.
Eigen::Vector2d image_motion_direction(const CameraIntrinsics& camera, const cv::Mat& depth,
                                       double depth_units_per_metre, const Pose& T_prev_cur);

// Length (pixels) of the image motion T_prev_cur causes: the RMS of the flow
// over the same 16 x 12 grid of depth samples as image_motion_direction, in
// the pixels of camera (pass a low-resolution camera and depth to measure
// cheaply, then scale). 0 when no sample has depth.
double image_motion_length(const CameraIntrinsics& camera, const cv::Mat& depth,
                           double depth_units_per_metre, const Pose& T_prev_cur);

// What motion blur does to depth. kSmear: mixed depths where foreground and
// background meet, planar interiors keep their depth. kSmearAndDrop: as
// kSmear, but where the mixed depth differs from the pixel's own by more
// than 10 % the pixel has no measurement (a structured-light sensor loses
// its pattern where the blur mixes near and far surfaces): thin objects such
// as chair legs vanish and depth edges fray, as in the paper's Fig. 4d.
enum class DepthBlur { kSmear, kSmearAndDrop };

// Motion blur of length_px pixels along direction (colour, in place) and the
// matching effect on depth (see DepthBlur). length_px <= 0: no change.
void apply_motion_blur(cv::Mat& color, cv::Mat& depth, double length_px,
                       const Eigen::Vector2d& direction, DepthBlur depth_blur = DepthBlur::kSmear);

}  // namespace rgbd

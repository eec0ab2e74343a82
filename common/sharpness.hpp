#pragma once

#include <opencv2/core.hpp>

namespace rgbd {

// A cheap focus measure for gating blurred frames, computed by the agent on
// the robot (carried in the frame message) or by the SLAM server for frames
// that come without it (paper section 4: the
// walking robot's vibration blurs frames): the variance of the Laplacian of
// the grey image at half resolution. Higher is sharper; comparable only
// between frames of the same camera and scene. BGR CV_8UC3 or CV_8UC1 input;
// about a millisecond at 640x480. Any thread.
float sharpness_score(const cv::Mat& image);

}  // namespace rgbd

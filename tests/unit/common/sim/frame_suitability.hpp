#pragma once

#include <string>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "common/types.hpp"

namespace rgbd::test {

// What the front-end needs of a synthetic frame: at least 300 ORB corners,
// spread over at least 10 of 16 image cells, valid depth on min_valid_share
// of the pixels, and 99 % of it within [min_depth_m, 4.5 m] (depth in the
// synthetic camera's 5000 units per metre). `what` names the frame in
// failure messages.
inline void expect_suits_visual_odometry(cv::ORB& orb, const RgbdFrame& frame,
                                         const std::string& what, double min_valid_share,
                                         double min_depth_m) {
  cv::Mat gray;
  cv::cvtColor(frame.color, gray, cv::COLOR_BGR2GRAY);
  std::vector<cv::KeyPoint> keypoints;
  orb.detect(gray, keypoints);
  EXPECT_GE(keypoints.size(), 300u) << what;
  int cells[4][4] = {};
  for (const cv::KeyPoint& k : keypoints)
    cells[static_cast<int>(k.pt.y) * 4 / gray.rows][static_cast<int>(k.pt.x) * 4 / gray.cols]++;
  int occupied = 0;
  for (auto& row : cells)
    for (int c : row) occupied += c >= 5;
  EXPECT_GE(occupied, 10) << what << ": keypoints not spread";
  const int valid = cv::countNonZero(frame.depth);
  EXPECT_GE(valid, min_valid_share * frame.depth.total()) << what;
  cv::Mat in_range;
  cv::inRange(frame.depth, min_depth_m * 5000, 4.5 * 5000, in_range);
  EXPECT_GE(cv::countNonZero(in_range), 0.99 * valid) << what;
}

}  // namespace rgbd::test

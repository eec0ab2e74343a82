#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "slam_server/core/depth_sampler.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/tracks.hpp"

namespace rgbd::slam {

// ORB keypoints of one frame, prepared for matching; `free` marks those not
// on top of an existing track (candidates for guided matches, new features
// and new tracks).
struct FrameKeypointSet {
  std::vector<cv::KeyPoint> keypoints;
  FrameKeypoints prepared;
  std::vector<bool> free;

  // The prepared keypoints with only the free ones usable (depth cleared on
  // the others).
  FrameKeypoints free_only() const;
};

// Free keypoints with depth become VO-only tracks until there are
// target_tracks.
void add_vo_tracks(const FrameKeypointSet& keypoints, const DepthSampler& depth, int target_tracks,
                   Tracks& tracks);

}  // namespace rgbd::slam

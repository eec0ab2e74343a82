#pragma once

#include <random>
#include <vector>

#include "common/result.hpp"
#include "common/types.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/rigid_estimation.hpp"

namespace rgbd::slam {

// A camera pose without a guess: the frame's ORB descriptors against map
// features (nearest two, ratio test), then RANSAC on the 3-D pairs.
struct DescriptorPoseConfig {
  int max_hamming = 50;
  double ratio = 0.8;
  // Descriptor pairs are mostly wrong: many hypotheses, no inlier share.
  int hypotheses = 2000;
  int min_inliers = 20;
  double inlier_distance_m = 0.04;
};

struct DescriptorPose {
  Pose T_world_cam = Pose::Identity();
  std::vector<GuidedMatch> inliers;
  double inlier_rmse_m = 0.0;
};

// The pose of a frame's keypoints against the features of `among` (every
// feature of the map without). ransac: the base RANSAC settings, overridden
// by config's hypotheses, inliers and distance.
Result<DescriptorPose> descriptor_pose(const FeatureMap& map, const FrameKeypoints& keypoints,
                                       const std::vector<FeatureId>* among,
                                       const DescriptorPoseConfig& config,
                                       const RansacConfig& ransac, std::mt19937& rng);

}  // namespace rgbd::slam

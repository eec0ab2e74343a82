#include "slam_server/core/descriptor_pose.hpp"

#include <string>

#include "slam_server/core/frame_result.hpp"

namespace rgbd::slam {

Result<DescriptorPose> descriptor_pose(const FeatureMap& map, const FrameKeypoints& keypoints,
                                       const std::vector<FeatureId>* among,
                                       const DescriptorPoseConfig& config,
                                       const RansacConfig& ransac, std::mt19937& rng) {
  using R = Result<DescriptorPose>;
  const std::vector<GuidedMatch> matches =
      map.match_by_descriptor(keypoints, config.max_hamming, config.ratio, among);
  if (static_cast<int>(matches.size()) < config.min_inliers)
    return R::failure(std::to_string(matches.size()) + " descriptor matches of " +
                      std::to_string(keypoints.descriptors.rows) + " keypoints against " +
                      std::to_string(among ? among->size() : map.size()) + " map features");
  Points3 p_world, p_cam;
  for (const GuidedMatch& m : matches) {
    p_world.push_back(map.find(m.feature)->p_world);
    p_cam.push_back(keypoints.p_cam[m.keypoint]);
  }
  RansacConfig settings = ransac;
  settings.hypotheses = config.hypotheses;
  settings.min_inliers = config.min_inliers;
  settings.min_inlier_ratio = 0.0;
  settings.inlier_distance_m = config.inlier_distance_m;
  auto consensus = estimate_rigid_ransac(p_world, p_cam, settings, rng);
  if (!consensus)
    return R::failure(consensus.error() + " (" + std::to_string(matches.size()) +
                      " descriptor matches)");
  DescriptorPose pose;
  pose.T_world_cam = orthonormalized(consensus->T_dst_src.inverse());
  for (int i : consensus->inliers) pose.inliers.push_back(matches[i]);
  pose.inlier_rmse_m = consensus->inlier_rmse_m;
  return pose;
}

}  // namespace rgbd::slam

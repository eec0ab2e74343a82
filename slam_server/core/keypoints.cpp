#include "slam_server/core/keypoints.hpp"

namespace rgbd::slam {

FrameKeypoints FrameKeypointSet::free_only() const {
  FrameKeypoints candidates = prepared;
  for (size_t i = 0; i < keypoints.size(); ++i)
    if (!free[i]) candidates.has_depth[i] = false;
  return candidates;
}

void add_vo_tracks(const FrameKeypointSet& keypoints, const DepthSampler& depth, int target_tracks,
                   Tracks& tracks) {
  for (size_t i = 0; i < keypoints.keypoints.size(); ++i) {
    if (static_cast<int>(tracks.size()) >= target_tracks) break;
    if (!keypoints.free[i] || !keypoints.prepared.has_depth[i]) continue;
    const Eigen::Vector3d& p = keypoints.prepared.p_cam[i];
    tracks.push_back({keypoints.keypoints[i].pt, p, true, kNoFeature,
                      depth.information_at(keypoints.prepared.px_undistorted[i], p.z())});
  }
}

}  // namespace rgbd::slam

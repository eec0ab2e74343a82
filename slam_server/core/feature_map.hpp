#pragma once

#include <cstdint>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "common/camera.hpp"
#include "slam_server/core/graph_types.hpp"

namespace rgbd::slam {

constexpr FeatureId kNoFeature = UINT32_MAX;

// A 3-D point feature as the front-end knows it: the back-end's latest
// position plus what matching needs (ORB descriptor, scale, viewing ray).
struct MapFeature {
  FeatureId id = 0;
  KeyframeId anchor = 0;
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  cv::Mat descriptor;  // 1x32 CV_8U ORB descriptor from the anchor keyframe
  int octave = 0;
  int observations = 1;
};

struct GuidedMatchingConfig {
  double search_radius_px = 12.0;  // image-plane window around the prediction
  double search_sphere_m = 0.12;   // measured 3-D point within this of the prediction
  int max_hamming = 64;
  double ratio = 0.85;  // best / second-best descriptor distance
  int octave_tolerance = 1;
  double max_depth_m = 5.0;  // features predicted beyond this are not searched
};

// Keypoints of one frame prepared for guided matching.
struct FrameKeypoints {
  std::vector<cv::Point2f> px_undistorted;
  std::vector<int> octave;
  cv::Mat descriptors;  // one row per keypoint
  std::vector<Eigen::Vector3d> p_cam;
  std::vector<bool> has_depth;
};

struct GuidedMatch {
  FeatureId feature = kNoFeature;
  int keypoint = -1;
  int distance = 0;
};

// The front-end's copy of the feature map. Owned by the front-end thread.
class FeatureMap {
 public:
  FeatureId add(KeyframeId anchor, const Eigen::Vector3d& p_world, const cv::Mat& descriptor,
                int octave);
  // A feature made elsewhere (another thread's copy of the map), with its id.
  void insert(MapFeature feature);
  const MapFeature* find(FeatureId id) const;
  MapFeature* find(FeatureId id);
  size_t size() const { return features_.size(); }

  // Takes the optimized positions of a back-end snapshot.
  void apply_snapshot(const MapSnapshot& snapshot);

  // Projects every feature not in `skip` with T_world_cam and looks for its
  // keypoint within the window; a keypoint goes to the closest descriptor.
  std::vector<GuidedMatch> match_guided(const Pose& T_world_cam, const CameraIntrinsics& camera,
                                        const FrameKeypoints& keypoints,
                                        const std::unordered_set<FeatureId>& skip,
                                        const GuidedMatchingConfig& config) const;

  // Without a pose: every keypoint with depth against every feature (or
  // those of `among` still in the map) by descriptor alone (nearest two,
  // ratio test); one match per feature.
  std::vector<GuidedMatch> match_by_descriptor(const FrameKeypoints& keypoints, int max_hamming,
                                               double ratio,
                                               const std::vector<FeatureId>* among = nullptr) const;

 private:
  std::unordered_map<FeatureId, MapFeature> features_;
  FeatureId next_id_ = 0;
};

}  // namespace rgbd::slam

#pragma once

#include <unordered_set>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "slam_server/core/feature_map.hpp"

namespace rgbd::slam {

// One Lucas-Kanade track: a point followed from image to image, with its
// 3-D position in the current and previous frame, and the map feature it
// re-observes (kNoFeature: a VO-only track).
struct Track {
  cv::Point2f px;  // distorted pixel in the latest image
  Eigen::Vector3d p_cam = Eigen::Vector3d::Zero();
  bool has_depth = false;
  FeatureId feature = kNoFeature;
  Eigen::Matrix3d information = Eigen::Matrix3d::Identity();  // of p_cam, from the noise model
  Eigen::Vector3d previous_p_cam = Eigen::Vector3d::Zero();   // in the previous frame
  bool previous_has_depth = false;
};

// The tracks a frame carries from stage to stage: the tracker moves them,
// the map localizer drops those that slid off their features and adds guided
// matches, the keyframe builder adds new features. Plain data, passed along.
using Tracks = std::vector<Track>;

// Drops the tracks marked in `drop` (indexed like tracks), keeping order.
void remove_tracks(Tracks& tracks, const std::vector<bool>& drop);

// The map features the tracks follow.
std::unordered_set<FeatureId> tracked_features(const Tracks& tracks);

// How many of `features` the tracks follow.
int count_tracked(const Tracks& tracks, const std::vector<FeatureId>& features);

}  // namespace rgbd::slam

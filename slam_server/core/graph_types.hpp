#pragma once

#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/types.hpp"

namespace rgbd::slam {

using KeyframeId = uint32_t;
using FeatureId = uint32_t;

// A pose vertex of the factor graph (paper eq. 1): a keyframe's camera pose in
// the map frame. Immutable once made, except the pose the back-end optimizes.
struct GraphKeyframe {
  KeyframeId id = 0;
  int64_t stamp_ns = 0;
  Pose T_world_kf = Pose::Identity();
  bool fixed = false;  // the gauge: the first keyframe is held fixed
};

// A feature vertex: a 3-D point expressed in the frame of the keyframe that
// first saw it (its anchor), as in the paper.
struct GraphFeature {
  FeatureId id = 0;
  KeyframeId anchor = 0;
  Eigen::Vector3d p_anchor = Eigen::Vector3d::Zero();
};

// A feature-to-pose edge t_ij in R^3: where keyframe i measured feature j, in
// keyframe i's camera frame, with the information matrix of that measurement.
struct FeatureMeasurement {
  KeyframeId keyframe = 0;
  FeatureId feature = 0;
  Eigen::Vector3d p_kf = Eigen::Vector3d::Zero();
  Eigen::Matrix3d information = Eigen::Matrix3d::Identity();
};

// A pose-to-pose edge T_ik in SE(3) from visual odometry. The information
// matrix orders the tangent as (translation, rotation).
struct PoseConstraint {
  KeyframeId from = 0;
  KeyframeId to = 0;
  Pose T_from_to = Pose::Identity();
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
};

// The whole factor graph, as the back-end thread owns it.
struct PoseGraph {
  std::map<KeyframeId, GraphKeyframe> keyframes;
  std::map<FeatureId, GraphFeature> features;
  std::vector<FeatureMeasurement> measurements;
  std::vector<PoseConstraint> pose_constraints;
};

// What the front-end hands over when it makes a keyframe: the keyframe, the
// features it anchors, every measurement it made (of its own and of older
// features) and optional VO pose-to-pose constraints.
struct KeyframeUpdate {
  GraphKeyframe keyframe;
  std::vector<GraphFeature> new_features;  // anchored at keyframe.id (or an older keyframe)
  std::vector<FeatureMeasurement> measurements;
  std::vector<PoseConstraint> pose_constraints;
};

// A loop found by appearance (LoopCloser): the keyframe's measurements of an
// older keyframe's features and the loop's pose edge, between keyframes the
// graph already has.
struct LoopConstraint {
  KeyframeId keyframe = 0;
  KeyframeId loop_keyframe = 0;
  std::vector<FeatureMeasurement> measurements;
  PoseConstraint edge;
};

// What the front-end receives after each solve: optimized keyframe poses and
// feature positions in the map frame. Shared immutable between threads.
struct MapSnapshot {
  uint64_t version = 0;  // increases with every published solve
  uint64_t loops = 0;    // loop constraints in the solved graph
  std::map<KeyframeId, Pose> T_world_kf;
  std::map<FeatureId, Eigen::Vector3d> p_world;
};

}  // namespace rgbd::slam

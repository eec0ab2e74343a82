#pragma once

#include "common/result.hpp"
#include "common/slam_records.hpp"
#include "rgbd_msg/rgbd_slam.h"

namespace rgbd::dds {

// ToMsg/FromMsg of the SLAM server's topics (slam/pose, slam/keyframes,
// slam/keyframe_previews, slam/graph). from_msg fails on what a receiver cannot use: non-finite
// poses, quaternions far from unit length, unknown enum values. Any thread.

rgbd_msg::Pose3D to_msg(const Pose& pose);
Result<Pose> from_msg(const rgbd_msg::Pose3D& msg);

rgbd_msg::TrackedPose to_msg(const PoseRecord& pose);
Result<PoseRecord> from_msg(const rgbd_msg::TrackedPose& msg);

rgbd_msg::Keyframe to_msg(const KeyframeRecord& keyframe);
Result<KeyframeRecord> from_msg(const rgbd_msg::Keyframe& msg);

// from_msg also checks the preview's sizes (check_keyframe_preview).
rgbd_msg::KeyframePreview to_msg(const KeyframePreviewRecord& preview);
Result<KeyframePreviewRecord> from_msg(const rgbd_msg::KeyframePreview& msg);

rgbd_msg::OptimizedGraph to_msg(const GraphRecord& graph);
Result<GraphRecord> from_msg(const rgbd_msg::OptimizedGraph& msg);

}  // namespace rgbd::dds

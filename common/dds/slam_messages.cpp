#include "common/dds/slam_messages.hpp"

#include <cmath>
#include <string>

#include "common/dds/frame_messages.hpp"
#include "common/keyframe_preview.hpp"

namespace rgbd {

const char* to_string(TrackingState state) {
  switch (state) {
    case TrackingState::kInitialized:
      return "initialized";
    case TrackingState::kTracking:
      return "tracking";
    case TrackingState::kVoOnly:
      return "vo-only";
    case TrackingState::kMapOnly:
      return "map-only";
    case TrackingState::kLost:
      return "lost";
  }
  return "unknown";
}

namespace dds {

rgbd_msg::Pose3D to_msg(const Pose& pose) {
  rgbd_msg::Pose3D msg;
  const Eigen::Vector3d t = pose.translation();
  const Eigen::Quaterniond q(pose.rotation());
  msg.position().x(t.x());
  msg.position().y(t.y());
  msg.position().z(t.z());
  msg.orientation().x(q.x());
  msg.orientation().y(q.y());
  msg.orientation().z(q.z());
  msg.orientation().w(q.w());
  return msg;
}

Result<Pose> from_msg(const rgbd_msg::Pose3D& msg) {
  const Eigen::Vector3d t(msg.position().x(), msg.position().y(), msg.position().z());
  Eigen::Quaterniond q(msg.orientation().w(), msg.orientation().x(), msg.orientation().y(),
                       msg.orientation().z());
  if (!t.allFinite() || !q.coeffs().allFinite()) {
    return Result<Pose>::failure("pose is not finite");
  }
  // Senders normalise; anything far from unit length is a corrupt sample.
  if (std::abs(q.norm() - 1.0) > 1e-3) {
    return Result<Pose>::failure("pose quaternion is not unit length (norm " +
                                 std::to_string(q.norm()) + ")");
  }
  q.normalize();
  Pose pose = Pose::Identity();
  pose.linear() = q.toRotationMatrix();
  pose.translation() = t;
  return pose;
}

namespace {

rgbd_msg::TrackingStatus to_msg(TrackingState state) {
  return static_cast<rgbd_msg::TrackingStatus>(static_cast<int>(state));
}

Result<TrackingState> from_msg(rgbd_msg::TrackingStatus status) {
  const int v = static_cast<int>(status);
  if (v < 0 || v > static_cast<int>(TrackingState::kLost)) {
    return Result<TrackingState>::failure("unknown tracking status " + std::to_string(v));
  }
  return static_cast<TrackingState>(v);
}

}  // namespace

rgbd_msg::TrackedPose to_msg(const PoseRecord& pose) {
  rgbd_msg::TrackedPose msg;
  msg.seq(pose.seq);
  msg.stamp_ns(pose.stamp_ns);
  msg.pose(to_msg(pose.T_world_cam));
  msg.status(to_msg(pose.state));
  msg.keyframe_id(pose.keyframe_id);
  msg.map_matches(pose.map_matches);
  msg.base_pose(to_msg(pose.T_map_base));
  msg.frame_id(pose.frame_id);
  msg.gravity_aligned(pose.gravity_aligned);
  return msg;
}

Result<PoseRecord> from_msg(const rgbd_msg::TrackedPose& msg) {
  auto pose = from_msg(msg.pose());
  if (!pose) return Result<PoseRecord>::failure(pose.error());
  auto state = from_msg(msg.status());
  if (!state) return Result<PoseRecord>::failure(state.error());
  PoseRecord record;
  record.seq = msg.seq();
  record.stamp_ns = msg.stamp_ns();
  record.T_world_cam = *pose;
  record.state = *state;
  record.keyframe_id = msg.keyframe_id();
  record.map_matches = msg.map_matches();
  auto base = from_msg(msg.base_pose());
  if (!base) return Result<PoseRecord>::failure("base pose: " + base.error());
  record.T_map_base = *base;
  record.frame_id = msg.frame_id();
  record.gravity_aligned = msg.gravity_aligned();
  return record;
}

rgbd_msg::Keyframe to_msg(const KeyframeRecord& keyframe) {
  rgbd_msg::Keyframe msg;
  msg.id(keyframe.id);
  msg.frame_seq(keyframe.frame.sequence);
  msg.stamp_ns(keyframe.frame.stamp_ns);
  msg.pose(to_msg(keyframe.T_world_cam));
  msg.intrinsics(to_msg(keyframe.frame.camera));
  msg.color_codec(to_msg(keyframe.frame.color_codec));
  msg.color(keyframe.frame.color);
  msg.depth_codec(to_msg(keyframe.frame.depth_codec));
  msg.depth(keyframe.frame.depth);
  return msg;
}

Result<KeyframeRecord> from_msg(const rgbd_msg::Keyframe& msg) {
  auto pose = from_msg(msg.pose());
  if (!pose) return Result<KeyframeRecord>::failure(pose.error());
  auto color_codec = from_msg(msg.color_codec());
  if (!color_codec) return Result<KeyframeRecord>::failure(color_codec.error());
  auto depth_codec = from_msg(msg.depth_codec());
  if (!depth_codec) return Result<KeyframeRecord>::failure(depth_codec.error());
  KeyframeRecord record;
  record.id = msg.id();
  record.T_world_cam = *pose;
  record.frame.sequence = msg.frame_seq();
  record.frame.stamp_ns = msg.stamp_ns();
  record.frame.depth_stamp_ns = msg.stamp_ns();
  record.frame.camera = from_msg(msg.intrinsics());
  record.frame.color_codec = *color_codec;
  record.frame.color = msg.color();
  record.frame.depth_codec = *depth_codec;
  record.frame.depth = msg.depth();
  return record;
}

rgbd_msg::KeyframePreview to_msg(const KeyframePreviewRecord& preview) {
  rgbd_msg::KeyframePreview msg;
  msg.id(preview.id);
  msg.frame_seq(preview.frame_seq);
  msg.stamp_ns(preview.stamp_ns);
  msg.pose(to_msg(preview.T_world_cam));
  msg.intrinsics(to_msg(preview.camera));
  msg.step(static_cast<uint32_t>(preview.step));
  msg.width(static_cast<uint32_t>(preview.width));
  msg.height(static_cast<uint32_t>(preview.height));
  msg.depth(preview.depth);
  msg.rgb(preview.rgb);
  return msg;
}

Result<KeyframePreviewRecord> from_msg(const rgbd_msg::KeyframePreview& msg) {
  using R = Result<KeyframePreviewRecord>;
  auto pose = from_msg(msg.pose());
  if (!pose) return R::failure(pose.error());
  if (msg.step() > static_cast<uint32_t>(kMaxPreviewSide) ||
      msg.width() > static_cast<uint32_t>(kMaxPreviewSide) ||
      msg.height() > static_cast<uint32_t>(kMaxPreviewSide))
    return R::failure("preview: step or size out of range");
  KeyframePreviewRecord record;
  record.id = msg.id();
  record.frame_seq = msg.frame_seq();
  record.stamp_ns = msg.stamp_ns();
  record.T_world_cam = *pose;
  record.camera = from_msg(msg.intrinsics());
  record.step = static_cast<int>(msg.step());
  record.width = static_cast<int>(msg.width());
  record.height = static_cast<int>(msg.height());
  record.depth = msg.depth();
  record.rgb = msg.rgb();
  if (Status s = check_keyframe_preview(record); !s) return R::failure(s.error());
  return record;
}

rgbd_msg::OptimizedGraph to_msg(const GraphRecord& graph) {
  rgbd_msg::OptimizedGraph msg;
  msg.version(graph.version);
  msg.stamp_ns(graph.stamp_ns);
  msg.keyframes().reserve(graph.keyframes.size());
  for (const KeyframePoseRecord& kf : graph.keyframes) {
    rgbd_msg::KeyframePose k;
    k.keyframe_id(kf.keyframe_id);
    k.stamp_ns(kf.stamp_ns);
    k.pose(to_msg(kf.T_world_cam));
    msg.keyframes().push_back(std::move(k));
  }
  return msg;
}

Result<GraphRecord> from_msg(const rgbd_msg::OptimizedGraph& msg) {
  GraphRecord graph;
  graph.version = msg.version();
  graph.stamp_ns = msg.stamp_ns();
  graph.keyframes.reserve(msg.keyframes().size());
  for (const auto& k : msg.keyframes()) {
    auto pose = from_msg(k.pose());
    if (!pose) {
      return Result<GraphRecord>::failure("keyframe " + std::to_string(k.keyframe_id()) + ": " +
                                          pose.error());
    }
    graph.keyframes.push_back({k.keyframe_id(), k.stamp_ns(), *pose});
  }
  return graph;
}

}  // namespace dds
}  // namespace rgbd

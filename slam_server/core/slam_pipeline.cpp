#include "slam_server/core/slam_pipeline.hpp"

#include "common/logging.hpp"

namespace rgbd::slam {

SlamPipeline::SlamPipeline(const SlamConfig& config, const CameraIntrinsics& camera,
                           bool keep_frame_results)
    : frontend_(config.frontend, camera),
      backend_(config.backend),
      keep_frame_results_(keep_frame_results) {}

FrameResult SlamPipeline::process(const RgbdFrame& frame) {
  // The front-end works on the newest optimized map from here on.
  const auto snapshot = backend_.latest();
  if (snapshot && snapshot->version > frontend_.applied_snapshot_version()) {
    frontend_.apply_snapshot(*snapshot);
    ++counters_.snapshots_applied;
  }

  KeyframeUpdate update;
  bool made_keyframe = false;
  FrameResult result = frontend_.process(frame, &update, &made_keyframe);
  if (made_keyframe) {
    const Status submitted = backend_.submit(std::move(update));
    if (submitted) {
      ++counters_.keyframes;
    } else {
      ++counters_.rejected_keyframes;
      get_logger("slam.pipeline")
          ->warn("keyframe of frame {} refused: {}", frame.sequence, submitted.error());
      // Not in the map: nobody downstream (the node publishes keyframes)
      // may take it for one.
      result.is_keyframe = false;
    }
  }
  ++counters_.frames;
  if (result.revisit) ++counters_.revisits;
  if (result.relocalized) ++counters_.relocalizations;
  if (result.blurred) ++counters_.blurred;
  if (result.keyframe_deferred) ++counters_.deferred_keyframes;
  if (result.loop_closed && result.is_keyframe) ++counters_.loop_closures;
  switch (result.status) {
    case TrackingStatus::kInitialized:
    case TrackingStatus::kTracking:
      ++counters_.tracking;
      break;
    case TrackingStatus::kVoOnly:
      ++counters_.vo_only;
      break;
    case TrackingStatus::kMapOnly:
      ++counters_.map_only;
      break;
    case TrackingStatus::kLost:
      ++counters_.lost;
      break;
  }
  if (result.failure.rfind("vo:", 0) == 0) ++counters_.vo_failures;
  FramePose& p = poses_.emplace_back();
  p.stamp_ns = result.stamp_ns;
  p.reference_keyframe = result.reference_keyframe;
  p.q_kf_cam = Eigen::Quaterniond(result.T_kf_cam.linear());
  p.t_kf_cam = result.T_kf_cam.translation();
  p.q_world_cam = Eigen::Quaterniond(result.T_world_cam.linear());
  p.t_world_cam = result.T_world_cam.translation();
  if (keep_frame_results_) results_.push_back(result);
  return result;
}

Status SlamPipeline::finish() {
  return backend_.finish();
}

namespace {

Pose make_pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  Pose T = Pose::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = t;
  return T;
}

}  // namespace

Pose SlamPipeline::pose_in(const MapSnapshot* snapshot, KeyframeId reference, const Pose& T_kf_cam,
                           const Pose& T_world_cam) {
  if (snapshot) {
    auto it = snapshot->T_world_kf.find(reference);
    if (it != snapshot->T_world_kf.end()) return it->second * T_kf_cam;
  }
  return T_world_cam;
}

Pose SlamPipeline::optimized_pose(const FrameResult& result) const {
  return pose_in(backend_.latest().get(), result.reference_keyframe, result.T_kf_cam,
                 result.T_world_cam);
}

Trajectory SlamPipeline::trajectory() const {
  const auto snapshot = backend_.latest();
  Trajectory trajectory;
  trajectory.reserve(poses_.size());
  for (const FramePose& p : poses_) {
    trajectory.push_back({p.stamp_ns, pose_in(snapshot.get(), p.reference_keyframe,
                                              make_pose(p.q_kf_cam, p.t_kf_cam),
                                              make_pose(p.q_world_cam, p.t_world_cam))});
  }
  return trajectory;
}

}  // namespace rgbd::slam

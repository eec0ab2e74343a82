#include "slam_server/core/slam_pipeline.hpp"

#include "common/logging.hpp"

namespace rgbd::slam {

SlamPipeline::SlamPipeline(const SlamConfig& config, const CameraIntrinsics& camera)
    : frontend_(config.frontend, camera), backend_(config.backend) {}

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
  results_.push_back(result);
  return result;
}

Status SlamPipeline::finish() {
  return backend_.finish();
}

namespace {

Pose pose_in(const MapSnapshot* snapshot, const FrameResult& r) {
  if (snapshot) {
    auto it = snapshot->T_world_kf.find(r.reference_keyframe);
    if (it != snapshot->T_world_kf.end()) return it->second * r.T_kf_cam;
  }
  return r.T_world_cam;
}

}  // namespace

Pose SlamPipeline::optimized_pose(const FrameResult& result) const {
  return pose_in(backend_.latest().get(), result);
}

Trajectory SlamPipeline::trajectory() const {
  const auto snapshot = backend_.latest();
  Trajectory trajectory;
  trajectory.reserve(results_.size());
  for (const FrameResult& r : results_)
    trajectory.push_back({r.stamp_ns, pose_in(snapshot.get(), r)});
  return trajectory;
}

}  // namespace rgbd::slam

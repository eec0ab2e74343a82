#pragma once

#include <deque>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "common/camera.hpp"
#include "common/timing.hpp"
#include "common/types.hpp"
#include "slam_server/core/backend.hpp"
#include "slam_server/core/frontend.hpp"
#include "slam_server/core/slam_config.hpp"

namespace rgbd::slam {

// Counters of one run, printed at the end and published as status later.
struct PipelineCounters {
  uint64_t frames = 0;
  uint64_t keyframes = 0;
  uint64_t tracking = 0;
  uint64_t vo_only = 0;
  uint64_t map_only = 0;
  uint64_t lost = 0;
  uint64_t vo_failures = 0;
  uint64_t rejected_keyframes = 0;  // updates the back-end refused
  uint64_t relocalizations = 0;     // lost frames found again against the whole map
  uint64_t revisits = 0;            // keyframes not made: the frame revisited an existing one
  uint64_t blurred = 0;             // frames below the blur gate
  uint64_t deferred_keyframes = 0;  // frames that needed a keyframe and were too blurred
  uint64_t loop_closures = 0;       // keyframes that closed a loop by appearance
  uint64_t snapshots_applied = 0;
};

// The SLAM pipeline object: front-end on the caller's thread, back-end in its
// own thread. Feed frames in order with process(); finish() runs the final
// optimization; trajectory() then holds a pose for every processed frame:
// its keyframe's optimized pose times the front-end's relative motion.
class SlamPipeline {
 public:
  // keep_frame_results: also keep every FrameResult (frame_results(), for
  // per-frame statistics); off, only the compact pose record per frame stays
  // (about 130 bytes instead of 350 for a long-running server).
  SlamPipeline(const SlamConfig& config, const CameraIntrinsics& camera,
               bool keep_frame_results = false);

  // One frame (colour + registered depth); returns the front-end's view.
  FrameResult process(const RgbdFrame& frame);
  // Drains the back-end and runs its final solve. Idempotent.
  Status finish();

  // Poses of every processed frame with the newest optimized keyframes.
  Trajectory trajectory() const;
  // One frame's pose with the newest optimized keyframes (what trajectory()
  // holds for it), for publishing while the run goes on.
  Pose optimized_pose(const FrameResult& result) const;
  // The back-end's newest solve (version 0 before the first). Any thread.
  std::shared_ptr<const MapSnapshot> latest_snapshot() const { return backend_.latest(); }
  // Every frame's FrameResult; empty unless keep_frame_results.
  const std::vector<FrameResult>& frame_results() const { return results_; }
  const PipelineCounters& counters() const { return counters_; }
  const StageTimings& frontend_timings() const { return frontend_.timings(); }
  BackendStats backend_stats() const { return backend_.stats(); }

 private:
  // What trajectory() needs of a frame: its keyframe and the poses relative
  // to it and (when the keyframe is unknown to the back-end) in the world.
  struct FramePose {
    int64_t stamp_ns = 0;
    KeyframeId reference_keyframe = 0;
    Eigen::Quaterniond q_kf_cam, q_world_cam;
    Eigen::Vector3d t_kf_cam, t_world_cam;
  };
  static Pose pose_in(const MapSnapshot* snapshot, KeyframeId reference, const Pose& T_kf_cam,
                      const Pose& T_world_cam);

  Frontend frontend_;
  Backend backend_;
  bool keep_frame_results_;
  std::deque<FramePose> poses_;  // a deque: no doubling reserve over hours of frames
  std::vector<FrameResult> results_;
  PipelineCounters counters_;
};

}  // namespace rgbd::slam

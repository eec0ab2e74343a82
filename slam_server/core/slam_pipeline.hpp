#pragma once

#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "common/camera.hpp"
#include "common/timing.hpp"
#include "common/types.hpp"
#include "slam_server/core/backend.hpp"
#include "slam_server/core/dense_alignment.hpp"
#include "slam_server/core/frame_result.hpp"
#include "slam_server/core/keyframe_builder.hpp"
#include "slam_server/core/keyframe_policy.hpp"
#include "slam_server/core/loop_closer.hpp"
#include "slam_server/core/map_frame.hpp"
#include "slam_server/core/map_localizer.hpp"
#include "slam_server/core/slam_config.hpp"
#include "slam_server/core/tracker.hpp"
#include "slam_server/core/tracking_map.hpp"
#include "slam_server/core/tracks.hpp"

namespace rgbd::slam {

// Counters of one run, printed at the end and published as status.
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
  uint64_t reanchored = 0;          // sharp frames with few map matches moved to a better pose
  uint64_t reanchor_refused = 0;    // ... whose search found none better
  uint64_t revisits = 0;            // keyframes not made: the frame revisited an existing one
  uint64_t blurred = 0;             // frames below the blur gate
  uint64_t deferred_keyframes = 0;  // frames that needed a keyframe and were too blurred
  uint64_t loop_closures = 0;       // loops closed by appearance (the loop closer's thread)
  uint64_t snapshots_applied = 0;
  uint64_t dense_refined = 0;    // frames whose pose the dense alignment refined
  uint64_t dense_refused = 0;    // dense alignments refused (the feature pose stays)
  uint64_t gravity_refused = 0;  // frames whose accelerometer contradicted the mounting
};

// The SLAM pipeline (DESIGN.md, "Stages of the SLAM server"): on the
// caller's thread the tracker, the map localizer, the keyframe policy and
// the keyframe builder; the back-end and the loop closer each in a thread of
// their own (or sequential, for deterministic tests). Feed frames in order
// with process(); finish() drains the loop closer and runs the final
// optimization; trajectory() then holds a pose for every processed frame:
// its keyframe's optimized pose times the front-end's relative motion.
class SlamPipeline {
 public:
  // keep_frame_results: also keep every FrameResult (frame_results(), for
  // per-frame statistics); off, only the compact pose record per frame stays
  // (about 130 bytes instead of 350 for a long-running server).
  // robot: where the camera sits on the robot, for the map frame (default:
  // a hand-held camera, the map frame is the first camera frame).
  SlamPipeline(const SlamConfig& config, const CameraIntrinsics& camera,
               bool keep_frame_results = false, RobotDescription robot = RobotDescription{});
  ~SlamPipeline();
  SlamPipeline(const SlamPipeline&) = delete;
  SlamPipeline& operator=(const SlamPipeline&) = delete;

  // One frame (colour + registered depth); returns the front-end's view.
  FrameResult process(const RgbdFrame& frame);
  // Drains the loop closer and the back-end and runs the final solve.
  // Idempotent.
  Status finish();

  // Poses of every processed frame with the newest optimized keyframes.
  Trajectory trajectory() const;
  // The same poses in the map frame (the camera in `map`, gravity up where
  // known): what the server writes and publishes.
  Trajectory map_trajectory() const;
  // The map frame (T_map_world) as estimated so far.
  const MapFrame& map_frame() const { return map_frame_; }
  // The first refusal of the map frame (an accelerometer contradicting the
  // mounting), or success.
  const Status& map_frame_status() const { return map_frame_status_; }
  // One frame's pose with the newest optimized keyframes (what trajectory()
  // holds for it), for publishing while the run goes on.
  Pose optimized_pose(const FrameResult& result) const;
  // The back-end's newest solve (version 0 before the first). Any thread.
  std::shared_ptr<const MapSnapshot> latest_snapshot() const { return backend_.latest(); }
  // Every frame's FrameResult; empty unless keep_frame_results.
  const std::vector<FrameResult>& frame_results() const { return results_; }
  PipelineCounters counters() const;
  // The tracking thread's stages; frontend.frame is a frame's whole time.
  const StageTimings& frontend_timings() const { return timings_; }
  const StageTimings& loop_timings() const { return loop_closer_.timings(); }
  BackendStats backend_stats() const { return backend_.stats(); }
  std::vector<LoopRecord> loops() const { return loop_closer_.loops(); }
  LoopCloserStats loop_stats() const { return loop_closer_.stats(); }

 private:
  // What the tracking thread's stages make of one frame.
  struct FrameOutput {
    FrameResult result;
    std::optional<KeyframeUpdate> keyframe;     // for the back-end
    std::optional<LoopKeyframe> loop_keyframe;  // for the loop closer, once accepted
  };
  // The keyframe the frames hang off, and the previous frame relative to it.
  struct Reference {
    KeyframeId id = 0;
    std::vector<FeatureId> features;  // its features the frames are expected to see
    Pose T_kf_previous = Pose::Identity();
  };
  FrameOutput track_frame(const RgbdFrame& frame);
  void apply_newest_snapshot();
  // The pose against the map from the VO guess (or the prediction), and the
  // tracking status; recovers when VO and the map both fail.
  Localization localize(const RgbdFrame& frame, const PreparedFrame& prepared,
                        const DepthSampler& depth, const VoEstimate& vo, FrameResult& result);
  // The pose refined by dense alignment against the reference keyframe.
  void refine_dense(Localization& at, const FrameResult& result);
  // After VO and the map both failed.
  void recover(const RgbdFrame& frame, const PreparedFrame& prepared, const DepthSampler& depth,
               Localization& at, FrameResult& result);
  // A keyframe is needed: guided matching, then a revisit or a new keyframe.
  void take_keyframe(const RgbdFrame& frame, const PreparedFrame& prepared,
                     const DepthSampler& depth, Localization& at, FrameOutput& out);
  // A blurred frame defers its keyframe; too few tracks are topped up.
  void defer_keyframe(const RgbdFrame& frame, const PreparedFrame& prepared,
                      const DepthSampler& depth, Localization& at);
  void make_keyframe(const RgbdFrame& frame, const FrameKeypointSet& keypoints,
                     const DepthSampler& depth, FrameOutput& out);
  void revisit_keyframe(KeyframeId id, const FrameKeypointSet& keypoints, const DepthSampler& depth,
                        FrameResult& result);
  void hand_over(FrameOutput& out);
  void count(const FrameResult& result);
  void record_pose(const FrameResult& result);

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

  const FrontendConfig config_;
  StageTimings timings_;
  // The tracking thread's random stream, one for every stage it runs, so
  // that a run is reproducible from one seed.
  std::mt19937 rng_;
  Tracker tracker_;
  MapLocalizer localizer_;
  KeyframePolicy policy_;
  KeyframeBuilder builder_;
  Backend backend_;
  LoopCloser loop_closer_;  // after backend_: it hands loops to it until it finishes
  DenseAligner dense_;

  // The data the stages pass along from frame to frame.
  Tracks tracks_;
  TrackingMap map_;
  Reference reference_;
  Pose T_world_previous_ = Pose::Identity();
  bool initialized_ = false;
  DenseFrame dense_frame_;  // this frame's pyramid (when dense alignment is on)
  // This frame's dense alignment against its reference keyframe, if any.
  struct DenseMeasurement {
    KeyframeId reference = 0;
    Pose T_cur_ref = Pose::Identity();
    Matrix6d information = Matrix6d::Zero();
  };
  std::optional<DenseMeasurement> dense_measurement_;
  // The newest keyframes' dense references (revisits go back to older ones).
  std::map<KeyframeId, DenseReference> dense_references_;

  MapFrame map_frame_;
  Status map_frame_status_ = Status::success();

  bool keep_frame_results_;
  std::deque<FramePose> poses_;  // a deque: no doubling reserve over hours of frames
  std::vector<FrameResult> results_;
  PipelineCounters counters_;
};

}  // namespace rgbd::slam

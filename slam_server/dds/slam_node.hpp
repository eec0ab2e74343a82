#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "common/process_status.hpp"
#include "common/result.hpp"
#include "common/robot_description.hpp"
#include "common/timing.hpp"
#include "common/types.hpp"
#include "slam_server/core/slam_config.hpp"
#include "slam_server/core/slam_pipeline.hpp"

namespace rgbd::slam {

// How the SLAM server sits on DDS. The algorithms' settings stay in
// SlamConfig; these are the process's transport choices.
struct SlamNodeOptions {
  std::string dds_xml;  // Fast DDS XML profiles file (deploy/dds/*.xml)
  std::string dds_profile = "rgbd_one_host";
  uint32_t domain = 0;
  // Frames QoS; must match the agent's: replay = reliable, nothing lost (a
  // live best-effort writer does not match it); live = best-effort, newest wins.
  bool live_frames = false;
  // Transient-local history of slam/keyframes: a late map server or viewer
  // gets this many keyframes (each ~200 KB of compressed frame).
  int32_t keyframe_history = 4096;
  // slam/keyframe_previews (the same history): every n-th pixel of every
  // n-th row of each keyframe, depth and colour, so that viewers draw clouds
  // without decoding frames (160x120 pixels, 96 KB, at VGA and 4). A viewer
  // takes every k-th of these pixels, so its cloud step is a multiple of it.
  int preview_step = 4;
  double status_period_s = 1.0;
  // After rgbd/end_of_stream: how long to wait for frames still missing.
  double end_grace_s = 3.0;
  // Stop when no frame came for this long after the first one (0 = never).
  double idle_timeout_s = 0.0;
  // Tests only: lossy UDP instead of the profile's transports
  // (dds::ParticipantOptions::test_loss_percent).
  std::optional<double> dds_test_loss_percent;
  // Where the camera sits on the robot: the map frame of everything
  // published. Nothing: the agent's (sent with its frames), else a hand-held
  // camera.
  std::optional<RobotDescription> robot;
};

// Counters of a node run; also what goes on slam/status.
struct SlamNodeCounters {
  uint64_t received = 0;  // samples taken from rgbd/frames
  uint64_t poses_published = 0;
  uint64_t keyframes_published = 0;
  uint64_t previews_published = 0;
  uint64_t graphs_published = 0;
  uint64_t missing = 0;          // sequence gaps: frames the agent sent that never came
  uint64_t dropped = 0;          // live QoS: taken but pushed out of the queue by newer ones
  bool end_of_stream = false;    // the agent said the stream ended
  uint64_t expected_frames = 0;  // from the end-of-stream message
};

// The SLAM server on DDS: subscribes to rgbd/frames (and rgbd/end_of_stream),
// checks and decodes each frame (FrameIntake), runs SlamPipeline, and
// publishes slam/pose for every frame, slam/keyframes with
// slam/keyframe_previews, slam/graph after each
// back-end solve, rgbd/frame_ack for the replaying agent's flow control, and
// slam/status with the counters. DDS stays inside the .cpp.
class SlamNode {
 public:
  // Creates the participant and every endpoint; fails with the reason.
  static Result<std::unique_ptr<SlamNode>> create(const SlamNodeOptions& options,
                                                  const SlamConfig& config);
  ~SlamNode();
  SlamNode(const SlamNode&) = delete;
  SlamNode& operator=(const SlamNode&) = delete;

  // Processes frames until the stream ends (end-of-stream and every frame
  // up to its last seq, or the grace time), idle timeout, or `stop`; then
  // runs the final optimization and publishes the final graph and status.
  // Calling thread. Fails only if nothing could be processed.
  Status run(const std::atomic<bool>& stop);

  // A pose for every accepted frame, with the final optimized keyframes.
  Trajectory trajectory() const;
  SlamNodeCounters counters() const;
  ProcessStatusRecord status() const;
  // nullptr until the first frame fixed the camera.
  const SlamPipeline* pipeline() const;
  const StageTimings& timings() const;

 private:
  SlamNode();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::slam

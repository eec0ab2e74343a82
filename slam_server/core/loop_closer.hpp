#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "common/camera.hpp"
#include "common/result.hpp"
#include "common/thread_annotations.hpp"
#include "common/timing.hpp"
#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/graph_types.hpp"
#include "slam_server/core/loop_detector.hpp"
#include "slam_server/core/rigid_estimation.hpp"

namespace rgbd::slam {

struct LoopCloserStats {
  uint64_t keyframes = 0;      // added to the place database
  uint64_t queries = 0;        // keyframes looked up
  uint64_t verifications = 0;  // candidates verified
  uint64_t loops = 0;          // verified and accepted by the back-end
  uint64_t refused_loops = 0;  // verified, refused by the back-end
  uint64_t waits = 0;          // queries skipped: the last loop was not solved yet
  uint64_t queue_max = 0;      // most keyframes waiting at once (threaded)
  uint64_t vocabulary_words = 0;
};

// The loop closer: a LoopDetector on its own low-priority thread, fed with
// new keyframes; verified loops go to the back-end through `sink`, and the
// next loop is looked for once a snapshot has the last one solved.
class LoopCloser {
 public:
  using SnapshotSource = std::function<std::shared_ptr<const MapSnapshot>()>;
  using LoopSink = std::function<Status(LoopConstraint)>;

  LoopCloser(LoopClosureConfig config, CameraIntrinsics camera, DepthNoiseConfig noise,
             RansacConfig ransac, uint32_t seed, SnapshotSource snapshots, LoopSink sink);
  // Calls finish().
  ~LoopCloser();
  LoopCloser(const LoopCloser&) = delete;
  LoopCloser& operator=(const LoopCloser&) = delete;

  // A new keyframe the back-end accepted. Threaded: queued, returns at once;
  // sequential: looked up before returning. From one producer thread.
  void add(LoopKeyframe keyframe);
  // Processes every queued keyframe and stops the thread. Idempotent.
  void finish();

  std::vector<LoopRecord> loops() const;
  LoopCloserStats stats() const;
  const StageTimings& timings() const { return timings_; }

 private:
  void worker_loop();
  void process(LoopKeyframe& keyframe);

  const bool enabled_;
  const bool threaded_;
  const SnapshotSource snapshots_;
  const LoopSink sink_;
  StageTimings timings_;
  // Owned by the thread that processes keyframes (the worker, or the
  // caller's in sequential mode).
  LoopDetector detector_;
  uint64_t submitted_loops_ = 0;  // a loop waits for the solve that closes it

  mutable Mutex queue_mutex_;
  ConditionVariable queue_cv_;
  std::deque<LoopKeyframe> queue_ GUARDED_BY(queue_mutex_);
  bool stopping_ GUARDED_BY(queue_mutex_) = false;

  mutable Mutex results_mutex_;
  std::vector<LoopRecord> loops_ GUARDED_BY(results_mutex_);
  LoopCloserStats stats_ GUARDED_BY(results_mutex_);

  Mutex lifecycle_mutex_;
  bool finished_ GUARDED_BY(lifecycle_mutex_) = false;
  std::thread worker_;  // threaded mode only; started last
};

}  // namespace rgbd::slam

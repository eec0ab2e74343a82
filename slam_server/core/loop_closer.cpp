#include "slam_server/core/loop_closer.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>

namespace rgbd::slam {

namespace {

// Loop closure is background work: on a two-core laptop it must yield to the
// tracking thread, whose latency is the robot's.
void lower_this_threads_priority() {
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  setpriority(PRIO_PROCESS, tid, 10);
}

}  // namespace

LoopCloser::LoopCloser(LoopClosureConfig config, CameraIntrinsics camera, DepthNoiseConfig noise,
                       RansacConfig ransac, uint32_t seed, SnapshotSource snapshots, LoopSink sink)
    : enabled_(config.enabled),
      threaded_(config.threaded),
      snapshots_(std::move(snapshots)),
      sink_(std::move(sink)),
      detector_(std::move(config), std::move(camera), noise, ransac, seed, timings_) {
  if (enabled_ && threaded_) worker_ = std::thread([this] { worker_loop(); });
}

LoopCloser::~LoopCloser() {
  finish();
}

void LoopCloser::add(LoopKeyframe keyframe) {
  if (!enabled_) return;
  if (!threaded_) {
    process(keyframe);
    return;
  }
  {
    MutexLock lock(queue_mutex_);
    if (stopping_) return;
    queue_.push_back(std::move(keyframe));
    MutexLock results(results_mutex_);
    stats_.queue_max = std::max<uint64_t>(stats_.queue_max, queue_.size());
  }
  queue_cv_.notify_one();
}

void LoopCloser::finish() {
  MutexLock lifecycle(lifecycle_mutex_);
  if (finished_) return;
  {
    MutexLock lock(queue_mutex_);
    stopping_ = true;
  }
  queue_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  finished_ = true;
}

void LoopCloser::worker_loop() {
  lower_this_threads_priority();
  for (;;) {
    LoopKeyframe next;
    {
      MutexLock lock(queue_mutex_);
      while (!stopping_ && queue_.empty()) queue_cv_.wait(queue_mutex_);
      // Keyframes queued before finish() are still looked up: the last
      // loops of a run matter most for its final solve.
      if (queue_.empty()) return;
      next = std::move(queue_.front());
      queue_.pop_front();
    }
    process(next);
  }
}

std::vector<LoopRecord> LoopCloser::loops() const {
  MutexLock lock(results_mutex_);
  return loops_;
}

LoopCloserStats LoopCloser::stats() const {
  MutexLock lock(results_mutex_);
  return stats_;
}

void LoopCloser::process(LoopKeyframe& keyframe) {
  const std::shared_ptr<const MapSnapshot> snapshot = snapshots_ ? snapshots_() : nullptr;
  const uint64_t solved_loops = snapshot ? snapshot->loops : 0;
  const bool query = submitted_loops_ <= solved_loops;
  std::optional<LoopDetection> loop = detector_.add(keyframe, snapshot.get(), query);
  const Status accepted =
      loop ? (sink_ ? sink_(std::move(loop->constraint)) : Status::success()) : Status::success();
  if (loop && accepted) ++submitted_loops_;
  MutexLock lock(results_mutex_);
  const LoopDetectorCounts& counts = detector_.counts();
  stats_.keyframes = counts.keyframes;
  stats_.queries = counts.queries;
  stats_.verifications = counts.verifications;
  stats_.vocabulary_words = counts.vocabulary_words;
  if (!query) ++stats_.waits;
  if (!loop) return;
  if (accepted) {
    ++stats_.loops;
    loops_.push_back(loop->record);
  } else {
    ++stats_.refused_loops;
    get_logger("slam.loops")
        ->warn("loop of keyframe {} refused by the back-end: {}", keyframe.id, accepted.error());
  }
}

}  // namespace rgbd::slam

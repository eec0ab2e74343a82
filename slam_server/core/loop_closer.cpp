#include "slam_server/core/loop_closer.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>

#include "slam_server/core/frame_result.hpp"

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
    : config_(std::move(config)),
      camera_(std::move(camera)),
      noise_(noise),
      ransac_(ransac),
      seed_(seed),
      snapshots_(std::move(snapshots)),
      sink_(std::move(sink)),
      log_(get_logger("slam.loops")),
      rng_(seed) {
  if (config_.enabled && config_.threaded) worker_ = std::thread([this] { worker_loop(); });
}

LoopCloser::~LoopCloser() {
  finish();
}

void LoopCloser::add(LoopKeyframe keyframe) {
  if (!config_.enabled) return;
  if (!config_.threaded) {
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

void LoopCloser::apply_latest_snapshot() {
  const std::shared_ptr<const MapSnapshot> snapshot = snapshots_ ? snapshots_() : nullptr;
  if (!snapshot || snapshot->version <= applied_version_) return;
  features_.apply_snapshot(*snapshot);
  for (const auto& [id, T] : snapshot->T_world_kf) T_world_kf_[id] = T;
  applied_version_ = snapshot->version;
}

void LoopCloser::train_vocabulary() {
  ScopedTimer timer(timings_, "loop.train");
  std::vector<cv::Mat> images;
  for (const auto& entry : untrained_) images.push_back(entry.second);
  vocabulary_ = BinaryVocabulary::train(images, config_.vocabulary_words, seed_);
  for (const auto& [kf, descriptors] : untrained_)
    places_.add(kf, vocabulary_.transform(descriptors));
  log_->info("place recognition: {} words trained on {} keyframes", vocabulary_.size(),
             untrained_.size());
  untrained_.clear();
  MutexLock lock(results_mutex_);
  stats_.vocabulary_words = vocabulary_.size();
}

void LoopCloser::process(LoopKeyframe& keyframe) {
  const KeyframeId id = keyframe.id;
  T_world_kf_[id] = keyframe.T_world_kf;
  keyframe_features_[id] = keyframe.features;
  for (MapFeature& f : keyframe.new_features) features_.insert(std::move(f));
  apply_latest_snapshot();
  {
    MutexLock lock(results_mutex_);
    ++stats_.keyframes;
  }
  if (vocabulary_.empty()) {
    // Online vocabulary: the first keyframes' descriptors, then their bags.
    untrained_.emplace_back(id, keyframe.keypoints.descriptors.clone());
    if (static_cast<int>(untrained_.size()) >= config_.training_keyframes) train_vocabulary();
    return;
  }
  BowVector bow;
  {
    ScopedTimer timer(timings_, "loop.bow");
    bow = vocabulary_.transform(keyframe.keypoints.descriptors);
  }
  const std::shared_ptr<const MapSnapshot> snapshot = snapshots_ ? snapshots_() : nullptr;
  const uint64_t solved_loops = snapshot ? snapshot->loops : 0;
  if (submitted_loops_ > solved_loops) {
    MutexLock lock(results_mutex_);
    ++stats_.waits;
  } else if (id >= static_cast<KeyframeId>(config_.min_keyframe_gap)) {
    ScopedTimer timer(timings_, "loop.query");
    LoopRecord record;
    if (auto loop = find_loop(keyframe, bow, &record)) {
      const Status accepted = sink_ ? sink_(std::move(*loop)) : Status::success();
      MutexLock lock(results_mutex_);
      if (accepted) {
        ++submitted_loops_;
        ++stats_.loops;
        loops_.push_back(record);
      } else {
        ++stats_.refused_loops;
        log_->warn("loop of keyframe {} refused by the back-end: {}", id, accepted.error());
      }
    }
  }
  places_.add(id, std::move(bow));
}

std::optional<LoopConstraint> LoopCloser::find_loop(const LoopKeyframe& keyframe,
                                                    const BowVector& bow, LoopRecord* record) {
  const KeyframeId id = keyframe.id;
  const auto candidates = places_.query(bow, id - static_cast<KeyframeId>(config_.min_keyframe_gap),
                                        config_.min_score, static_cast<size_t>(config_.candidates));
  {
    MutexLock lock(results_mutex_);
    ++stats_.queries;
  }
  for (const PlaceDatabase::Candidate& candidate : candidates) {
    const auto features = keyframe_features_.find(candidate.keyframe);
    if (features == keyframe_features_.end() || features->second.empty()) continue;
    int seen = 0;
    for (FeatureId f : features->second) seen += keyframe.tracked.count(f) ? 1 : 0;
    if (seen > config_.max_covisibility * features->second.size()) continue;
    {
      MutexLock lock(results_mutex_);
      ++stats_.verifications;
    }
    auto loop = descriptor_pose(features_, keyframe.keypoints, &features->second,
                                config_.verification, ransac_, rng_);
    if (!loop) {
      log_->debug("keyframe {}: loop candidate {} (score {:.3f}) refused: {}", id,
                  candidate.keyframe, candidate.score, loop.error());
      continue;
    }
    const Pose correction = keyframe.T_world_kf.inverse() * loop->T_world_cam;
    log_->info(
        "keyframe {}: closes a loop with keyframe {} (score {:.3f}, {} inliers, rmse {:.1f} "
        "mm); the drift it corrects: {:.1f} mm, {:.2f} deg",
        id, candidate.keyframe, candidate.score, loop->inliers.size(), loop->inlier_rmse_m * 1e3,
        correction.translation().norm() * 1e3, rotation_deg(correction));
    LoopConstraint constraint;
    constraint.keyframe = id;
    constraint.loop_keyframe = candidate.keyframe;
    for (const GuidedMatch& m : loop->inliers) {
      const Eigen::Vector3d& p = keyframe.keypoints.p_cam[m.keypoint];
      const cv::Point2f& px = keyframe.keypoints.px_undistorted[m.keypoint];
      const auto info = point_information(camera_, px.x, px.y, p.z(), noise_);
      constraint.measurements.push_back(
          {id, m.feature, p, info ? *info : Eigen::Matrix3d::Identity()});
    }
    PoseConstraint& edge = constraint.edge;
    edge.from = candidate.keyframe;
    edge.to = id;
    edge.T_from_to = T_world_kf_.at(candidate.keyframe).inverse() * loop->T_world_cam;
    auto info = vo_edge_information(static_cast<int>(loop->inliers.size()), loop->inlier_rmse_m);
    if (info) edge.information = *info;
    record->keyframe = id;
    record->sequence = keyframe.sequence;
    record->loop_keyframe = candidate.keyframe;
    record->inliers = static_cast<int>(loop->inliers.size());
    record->score = candidate.score;
    record->correction_m = correction.translation().norm();
    record->correction_deg = rotation_deg(correction);
    return constraint;
  }
  return std::nullopt;
}

}  // namespace rgbd::slam

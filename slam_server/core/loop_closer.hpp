#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/camera.hpp"
#include "common/logging.hpp"
#include "common/result.hpp"
#include "common/thread_annotations.hpp"
#include "common/timing.hpp"
#include "common/types.hpp"
#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/descriptor_pose.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/graph_types.hpp"
#include "slam_server/core/place_recognition.hpp"
#include "slam_server/core/rigid_estimation.hpp"

namespace rgbd::slam {

// Loop closure by appearance, for the loops guided matching cannot close
// because the drifted pose guess puts the old features out of its window
// (paper section 4). Each new keyframe's ORB descriptors become a bag of
// words; older keyframes that look alike are verified by a descriptor pose
// against their features; a verified loop adds the keyframe's measurements
// of those features and a loop pose edge to the back-end graph, whose next
// solve bends the trajectory and the map onto the loop.
struct LoopClosureConfig {
  bool enabled = true;
  // In its own thread (false: inside the keyframe's processing, as the
  // back-end's sequential mode, for deterministic tests).
  bool threaded = true;
  int vocabulary_words = 500;
  int training_keyframes = 10;  // the vocabulary is trained on the first keyframes' descriptors
  int min_keyframe_gap = 20;    // candidates are at least this many keyframes older
  double min_score = 0.05;      // bag-of-words similarity in [0, 1]
  int candidates = 3;           // best-scoring candidates verified, best first
  // A candidate the frame already tracks this share of features of is
  // connected, not a loop.
  double max_covisibility = 0.3;
  DescriptorPoseConfig verification{50, 0.8, 1000, 40, 0.04};
};

// What the loop closer gets of a new keyframe (copied: it runs on its own
// thread).
struct LoopKeyframe {
  KeyframeId id = 0;
  uint64_t sequence = 0;  // the frame that made it
  Pose T_world_kf = Pose::Identity();
  // Every ORB descriptor of the keyframe; depth only where no track of an
  // older feature was (the keypoints a loop may claim).
  FrameKeypoints keypoints;
  std::vector<FeatureId> features;        // measured or anchored by the keyframe
  std::vector<MapFeature> new_features;   // anchored by it, in the map frame
  std::unordered_set<FeatureId> tracked;  // map features tracked when it was made
};

// A closed loop, as reported.
struct LoopRecord {
  KeyframeId keyframe = 0;
  uint64_t sequence = 0;
  KeyframeId loop_keyframe = 0;
  int inliers = 0;
  double score = 0.0;
  double correction_m = 0.0;  // the drift the loop corrects
  double correction_deg = 0.0;
};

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

// The loop closer: vocabulary training, bag-of-words queries and
// verification, on its own thread fed with new keyframes; verified loops go
// to the back-end through `sink`. Keeps its own copy of the features and
// keyframe poses it needs, updated from the back-end's snapshots.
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
  void apply_latest_snapshot();
  void train_vocabulary();
  // The first candidate that passes verification, as a constraint.
  std::optional<LoopConstraint> find_loop(const LoopKeyframe& keyframe, const BowVector& bow,
                                          LoopRecord* record);

  const LoopClosureConfig config_;
  const CameraIntrinsics camera_;
  const DepthNoiseConfig noise_;
  const RansacConfig ransac_;
  const uint32_t seed_;  // of the vocabulary's training and the verification's RANSAC
  const SnapshotSource snapshots_;
  const LoopSink sink_;
  std::shared_ptr<spdlog::logger> log_;
  StageTimings timings_;

  // Owned by the thread that processes keyframes (the worker, or the
  // caller's in sequential mode); finish() touches them only after the join.
  std::mt19937 rng_;
  FeatureMap features_;
  std::map<KeyframeId, Pose> T_world_kf_;
  std::unordered_map<KeyframeId, std::vector<FeatureId>> keyframe_features_;
  BinaryVocabulary vocabulary_;
  PlaceDatabase places_;
  std::vector<std::pair<KeyframeId, cv::Mat>> untrained_;  // descriptors until the vocabulary
  uint64_t applied_version_ = 0;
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

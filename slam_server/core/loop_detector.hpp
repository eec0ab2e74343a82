#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "common/camera.hpp"
#include "common/logging.hpp"
#include "common/timing.hpp"
#include "common/types.hpp"
#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/descriptor_pose.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/graph_types.hpp"
#include "slam_server/core/place_recognition.hpp"
#include "slam_server/core/rigid_estimation.hpp"
#include "slam_server/core/tracking_map.hpp"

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

// A verified loop: the constraint for the back-end and its report.
struct LoopDetection {
  LoopConstraint constraint;
  LoopRecord record;
};

struct LoopDetectorCounts {
  uint64_t keyframes = 0;      // added to the place database
  uint64_t queries = 0;        // keyframes looked up
  uint64_t verifications = 0;  // candidates verified
  uint64_t vocabulary_words = 0;
};

// Loop detection, single-threaded: the online vocabulary, the keyframes'
// bags of words, and verification of the candidates by a descriptor pose
// against their features. Keeps its own copy of the features and keyframe
// poses it needs (LoopKeyframe, then the back-end's snapshots). LoopCloser
// runs it on its thread.
class LoopDetector {
 public:
  LoopDetector(LoopClosureConfig config, CameraIntrinsics camera, DepthNoiseConfig noise,
               RansacConfig ransac, uint32_t seed, StageTimings& timings);

  // Adds a keyframe (after taking `snapshot`, the back-end's newest, if
  // any); with `query`, first looks for an older keyframe it closes a loop
  // with.
  std::optional<LoopDetection> add(LoopKeyframe& keyframe, const MapSnapshot* snapshot, bool query);
  const LoopDetectorCounts& counts() const { return counts_; }

 private:
  void train_vocabulary();
  // The first candidate that passes verification.
  std::optional<LoopDetection> find_loop(const LoopKeyframe& keyframe, const BowVector& bow);

  const LoopClosureConfig config_;
  const CameraIntrinsics camera_;
  const DepthNoiseConfig noise_;
  const RansacConfig ransac_;
  const uint32_t seed_;  // of the vocabulary's training and the verification's RANSAC
  std::shared_ptr<spdlog::logger> log_;
  StageTimings& timings_;

  std::mt19937 rng_;
  TrackingMap map_;  // this thread's copy: the features, poses and features per keyframe
  BinaryVocabulary vocabulary_;
  PlaceDatabase places_;
  std::vector<std::pair<KeyframeId, cv::Mat>> untrained_;  // descriptors until the vocabulary
  LoopDetectorCounts counts_;
};

}  // namespace rgbd::slam

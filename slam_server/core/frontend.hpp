#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include "common/camera.hpp"
#include "common/logging.hpp"
#include "common/result.hpp"
#include "common/timing.hpp"
#include "common/types.hpp"
#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/graph_types.hpp"
#include "slam_server/core/place_recognition.hpp"
#include "slam_server/core/pose_refinement.hpp"
#include "slam_server/core/rigid_estimation.hpp"

namespace rgbd::slam {

struct TrackerConfig {
  int orb_features = 1000;  // strongest ORB keypoints detected per keyframe
  float orb_scale_factor = 1.2f;
  int orb_levels = 8;
  int orb_fast_threshold = 20;
  int lk_window_px = 15;
  int lk_levels = 3;
  int lk_iterations = 30;
  double lk_epsilon = 0.01;
  double max_forward_backward_px = 0.0;  // > 0: forward-backward LK check (doubles LK cost)
  int min_tracks = 150;                  // fewer surviving tracks force re-detection (a keyframe)
  int target_tracks = 400;               // a keyframe tops the tracks up to this many
  double min_keypoint_distance_px = 3.0;
  double image_border_px = 8.0;
};

struct DepthConfig {
  double min_m = 0.1;
  double max_m = 6.0;
  double max_edge_jump = 0.03;  // relative depth jump in the 3x3 neighbourhood that marks an edge
  // Colour and depth of a Kinect are not taken at the same time (TUM: up to
  // 17 ms apart); move each depth value to the colour time with the current
  // motion estimate.
  bool compensate_time_offset = true;
};

struct KeyframeConfig {
  double min_covisibility = 0.7;  // share of the last keyframe's measured features still tracked
  double max_translation_m = 0.10;
  double max_rotation_deg = 8.0;
  int max_frames_between = 15;
  int max_new_features = 500;
  int pose_edge_below_measurements = 80;  // add a VO pose-to-pose edge when fewer re-observed
  double min_new_feature_distance_m = 0.01;
  // A frame that needs a keyframe where one already is (the camera stands
  // still or comes back) attaches to that keyframe instead of adding a new
  // one, so the map grows with the place seen, not with time. The old
  // keyframe must be this close and still see min_covisibility of its
  // features after guided matching (lower than min_covisibility: what a
  // new keyframe would add is then mostly there already).
  bool reuse_on_revisit = true;
  double revisit_max_translation_m = 0.05;
  double revisit_max_rotation_deg = 5.0;
  double revisit_min_covisibility = 0.6;
};

// A camera pose without a guess: the frame's ORB descriptors against map
// features (nearest two, ratio test), then RANSAC on the 3-D pairs.
struct DescriptorPoseConfig {
  int max_hamming = 50;
  double ratio = 0.8;
  // Descriptor pairs are mostly wrong: many hypotheses, no inlier share.
  int hypotheses = 2000;
  int min_inliers = 20;
  double inlier_distance_m = 0.04;
};

// Finding the map again after VO and guided matching around the last pose
// both failed: a descriptor pose against every map feature, then guided
// matching at that pose.
struct RelocalizationConfig {
  bool enabled = true;
  DescriptorPoseConfig search;
};

// Loop closure by appearance, for the loops guided matching cannot close
// because the drifted pose guess puts the old features out of its window
// (paper section 4). Each new keyframe's ORB descriptors become a bag of
// words; older keyframes that look alike are verified by a descriptor pose
// against their features; a verified loop adds the keyframe's measurements
// of those features and a loop pose edge to the back-end graph, whose next
// solve bends the trajectory and the map onto the loop.
struct LoopClosureConfig {
  bool enabled = true;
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

// Keyframes only from sharp frames (paper section 4: the tripod gait's
// vibration blurs frames, and a blurred keyframe anchors displaced features
// and smeared depth in the map). A blurred frame is still tracked (VO and the
// map give its pose) but a keyframe it calls for waits for the next sharp one.
struct BlurGatingConfig {
  bool enabled = true;
  // Blurred: sharpness (common/sharpness.hpp: the agent's score, or computed
  // here when a frame comes without one) below this share of the sharpest of
  // the last window_frames frames. Relative, so that one setting fits
  // cameras and scenes whose absolute scores differ by orders of magnitude.
  double min_relative_sharpness = 0.5;
  int window_frames = 30;
  // A keyframe deferred this many frames is made anyway (a long blurred
  // stretch must not starve the map).
  int max_deferred_frames = 30;
};

struct FrontendConfig {
  TrackerConfig tracker;
  DepthConfig depth;
  RansacConfig ransac;
  PoseRefinementConfig refinement;
  GuidedMatchingConfig matching;
  KeyframeConfig keyframes;
  RelocalizationConfig relocalization;
  BlurGatingConfig blur_gating;
  LoopClosureConfig loop_closure;
  DepthNoiseConfig noise;
  uint32_t seed = 42;
};

enum class TrackingStatus {
  kInitialized,  // the first frame: the map's origin
  kTracking,     // pose from VO refined against the map
  kVoOnly,       // VO succeeded, too few map features: pose is the VO guess
  kMapOnly,      // VO failed, the map alone gave the pose
  kLost,         // neither: the pose is the last one, reported as lost
};
const char* to_string(TrackingStatus status);

// What the front-end tells about one frame.
struct FrameResult {
  uint64_t sequence = 0;
  int64_t stamp_ns = 0;
  TrackingStatus status = TrackingStatus::kLost;
  Pose T_world_cam = Pose::Identity();  // the front-end's estimate at the time
  KeyframeId reference_keyframe = 0;
  Pose T_kf_cam = Pose::Identity();  // relative to the reference keyframe
  bool is_keyframe = false;
  bool revisit = false;      // needed a keyframe, attached to an existing one it revisits
  bool relocalized = false;  // lost, found again by descriptor matching against the whole map
  float sharpness = 0.0f;    // focus score: the agent's, else computed for the gate (0: neither)
  bool blurred = false;      // below the blur gate: never a keyframe
  bool keyframe_deferred = false;  // needed a keyframe, was blurred: waits for a sharp frame
  bool loop_closed = false;        // the keyframe closed a loop with loop_keyframe
  KeyframeId loop_keyframe = 0;
  int loop_inliers = 0;
  int tracks = 0;
  int vo_inliers = 0;
  int map_matches = 0;     // map features re-observed and kept by the refinement
  int guided_matches = 0;  // map features found again by guided matching (keyframes)
  int new_features = 0;
  std::string failure;  // why VO or the map refinement failed, if one did
};

// The visual front-end (paper section 2.2): Lucas-Kanade tracks seeded by ORB,
// preemptive-RANSAC VO, pose refinement against the feature map, keyframes
// with guided matching. Single-threaded: one caller thread.
class Frontend {
 public:
  Frontend(FrontendConfig config, CameraIntrinsics camera);

  // Processes one frame; when it becomes a keyframe, *update receives what the
  // back-end must add.
  FrameResult process(const RgbdFrame& frame, KeyframeUpdate* update, bool* made_keyframe);

  // Takes optimized poses and features from the back-end (any version newer
  // than the last applied).
  void apply_snapshot(const MapSnapshot& snapshot);

  const FeatureMap& map() const { return map_; }
  const StageTimings& timings() const { return timings_; }
  uint64_t applied_snapshot_version() const { return applied_version_; }

 private:
  struct Track {
    cv::Point2f px;  // distorted pixel in the latest image
    Eigen::Vector3d p_cam = Eigen::Vector3d::Zero();
    bool has_depth = false;
    FeatureId feature = kNoFeature;
    Eigen::Matrix3d information = Eigen::Matrix3d::Identity();  // of p_cam, from the noise model
    Eigen::Vector3d previous_p_cam = Eigen::Vector3d::Zero();   // in the previous frame
    bool previous_has_depth = false;
  };

  // Drops the tracks marked in `drop` (indexed like tracks_), keeping order.
  void remove_tracks(const std::vector<bool>& drop);
  // Moves the tracks into the new image; survivors keep their previous 3-D point.
  void track_features(const std::vector<cv::Mat>& pyramid);
  void measure_depth(const RgbdFrame& frame, std::vector<Track>& tracks) const;
  // The 3-D point (colour camera at the colour time) behind distorted pixel px
  // with undistorted position px_undistorted; false without valid depth.
  bool point_at(const RgbdFrame& frame, const cv::Point2f& px, const cv::Point2f& px_undistorted,
                Eigen::Vector3d* p_cam) const;
  bool depth_at(const cv::Mat& depth, double units_per_metre, const cv::Point2f& px,
                double* z) const;
  // Maps points of the depth camera at the depth time into the colour camera
  // at the colour time, from the constant-velocity motion.
  Pose depth_to_color_motion(const RgbdFrame& frame) const;
  Eigen::Matrix3d information_at(const cv::Point2f& px_undistorted, double z) const;
  // ORB keypoints of a keyframe, prepared for matching; `free` marks those
  // not on top of an existing track.
  struct KeyframeKeypoints {
    std::vector<cv::KeyPoint> keypoints;
    FrameKeypoints prepared;
    std::vector<bool> free;
  };

  // A new keyframe at the frame's pose from its (already guided-matched) keypoints.
  void make_keyframe(const RgbdFrame& frame, KeyframeKeypoints keypoints, FrameResult& result,
                     KeyframeUpdate* update);
  // The existing keyframe the frame revisits (reuse_on_revisit), if any.
  std::optional<KeyframeId> revisited_keyframe(const Pose& T_world_cam) const;
  // Makes `id` the reference keyframe again; free keypoints top up the tracks.
  void revisit_keyframe(KeyframeId id, const KeyframeKeypoints& keypoints, FrameResult& result);
  struct DescriptorPose {
    Pose T_world_cam = Pose::Identity();
    std::vector<GuidedMatch> inliers;
    double inlier_rmse_m = 0.0;
  };
  // A descriptor pose against the map features of `among` (all without).
  Result<DescriptorPose> descriptor_pose(const FrameKeypoints& keypoints,
                                         const std::vector<FeatureId>* among,
                                         const DescriptorPoseConfig& config);
  // Bags the new keyframe's words and, when an older keyframe that looks
  // alike passes verification, adds the loop's measurements and edge.
  void close_loop(KeyframeId id, KeyframeKeypoints& keypoints, FrameResult& result,
                  KeyframeUpdate* update);
  // Fresh keypoints with depth as tracks without a map feature (VO only), up
  // to target_tracks.
  void add_vo_tracks(const KeyframeKeypoints& keypoints);
  // After VO and the map both failed: guided matching around the last pose and
  // fresh tracks; the status says whether the map was found again.
  void recover(const RgbdFrame& frame, const cv::Mat& gray, FrameResult& result);
  KeyframeKeypoints detect_keypoints(const RgbdFrame& frame, const cv::Mat& gray);
  // Guided matching of map features no track follows; matches become tracks.
  void match_untracked_features(KeyframeKeypoints& keypoints, FrameResult& result);
  // Every tracked map feature with depth becomes a measurement of keyframe id.
  void measure_tracked_features(KeyframeId id, KeyframeUpdate* update);
  // Anchors new features at keyframe id; returns how many.
  int add_new_features(KeyframeId id, const Pose& T_world_kf, const KeyframeKeypoints& keypoints,
                       KeyframeUpdate* update);
  void refine_against_map(FrameResult& result);
  int measured_from_last_keyframe() const;
  // Scores the frame (its own score or computed from gray) and says whether
  // the blur gate holds it back from becoming a keyframe.
  bool blurred(const RgbdFrame& frame, const cv::Mat& gray, FrameResult& result);
  std::unordered_set<FeatureId> tracked_features() const;

  FrontendConfig config_;
  CameraIntrinsics camera_;
  std::shared_ptr<spdlog::logger> log_;
  cv::Ptr<cv::ORB> orb_;
  std::mt19937 rng_;
  FeatureMap map_;
  StageTimings timings_;

  std::vector<Track> tracks_;
  std::vector<cv::Mat> previous_pyramid_;
  bool initialized_ = false;
  Pose T_world_previous_ = Pose::Identity();
  Pose T_previous_motion_ = Pose::Identity();  // last frame-to-frame motion, for prediction
  int64_t previous_stamp_ns_ = 0;
  Pose T_color_depth_ = Pose::Identity();  // of the frame being processed

  std::map<KeyframeId, Pose> T_world_kf_;  // latest known keyframe poses
  KeyframeId last_keyframe_ = 0;
  KeyframeId next_keyframe_id_ = 0;
  Pose T_kf_previous_ = Pose::Identity();  // previous frame relative to last_keyframe_
  std::vector<FeatureId> last_keyframe_features_;
  // Features each keyframe measured or anchored, for revisits.
  std::unordered_map<KeyframeId, std::vector<FeatureId>> keyframe_features_;
  uint64_t frames_since_keyframe_ = 0;
  BinaryVocabulary vocabulary_;
  PlaceDatabase places_;
  std::vector<std::pair<KeyframeId, cv::Mat>>
      untrained_;  // descriptors until the vocabulary exists
  // A loop waits for the solve that closes it before the next is looked for.
  std::optional<KeyframeId> unsolved_loop_;
  std::deque<float> recent_sharpness_;  // the blur gate's window
  int deferred_frames_ = 0;             // frames since a keyframe was first deferred
  uint64_t applied_version_ = 0;
};

}  // namespace rgbd::slam

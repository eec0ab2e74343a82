#pragma once

#include <cstdint>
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
#include "common/timing.hpp"
#include "common/types.hpp"
#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/feature_map.hpp"
#include "slam_server/core/graph_types.hpp"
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

// Finding the map again after VO and guided matching around the last pose
// both failed: the frame's ORB descriptors against every map feature, then
// RANSAC on the 3-D pairs (no pose guess), then guided matching at that pose.
struct RelocalizationConfig {
  bool enabled = true;
  int max_hamming = 50;
  double ratio = 0.8;
  // Descriptor pairs are mostly wrong: many hypotheses, no inlier share.
  int hypotheses = 2000;
  int min_inliers = 20;
  double inlier_distance_m = 0.04;
};

struct FrontendConfig {
  TrackerConfig tracker;
  DepthConfig depth;
  RansacConfig ransac;
  PoseRefinementConfig refinement;
  GuidedMatchingConfig matching;
  KeyframeConfig keyframes;
  RelocalizationConfig relocalization;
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
  void make_keyframe(const RgbdFrame& frame, const KeyframeKeypoints& keypoints,
                     FrameResult& result, KeyframeUpdate* update);
  // The existing keyframe the frame revisits (reuse_on_revisit), if any.
  std::optional<KeyframeId> revisited_keyframe(const Pose& T_world_cam) const;
  // Makes `id` the reference keyframe again; free keypoints top up the tracks.
  void revisit_keyframe(KeyframeId id, const KeyframeKeypoints& keypoints, FrameResult& result);
  // The camera pose from descriptor matches against the whole map, or nullopt.
  std::optional<Pose> relocalize(const KeyframeKeypoints& keypoints, std::string* why);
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
  uint64_t applied_version_ = 0;
};

}  // namespace rgbd::slam

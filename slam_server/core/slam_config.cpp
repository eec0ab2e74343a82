#include "slam_server/core/slam_config.hpp"

#include "common/config.hpp"

namespace rgbd::slam {

// The field lists and range checks of the sections, in this namespace (not
// an anonymous one) so that read_section and emit_section find them.

template <typename Visitor>
static void fields(Visitor& v, TrackerConfig& c) {
  v.field("orb_features", c.orb_features);
  v.field("orb_scale_factor", c.orb_scale_factor);
  v.field("orb_levels", c.orb_levels);
  v.field("orb_fast_threshold", c.orb_fast_threshold);
  v.field("lk_window_px", c.lk_window_px);
  v.field("lk_levels", c.lk_levels);
  v.field("lk_iterations", c.lk_iterations);
  v.field("lk_epsilon", c.lk_epsilon);
  v.field("max_forward_backward_px", c.max_forward_backward_px);
  v.field("min_tracks", c.min_tracks);
  v.field("target_tracks", c.target_tracks);
  v.field("min_keypoint_distance_px", c.min_keypoint_distance_px);
  v.field("image_border_px", c.image_border_px);
}

static void check(ConfigReader& r, const TrackerConfig& c) {
  r.require(c.orb_features >= 50 && c.orb_features <= 10000, "orb_features", "in [50, 10000]");
  r.require(c.orb_scale_factor > 1.0f && c.orb_scale_factor < 2.0f, "orb_scale_factor",
            "in (1, 2)");
  r.require(c.orb_levels >= 1 && c.orb_levels <= 16, "orb_levels", "in [1, 16]");
  r.require(c.orb_fast_threshold >= 1 && c.orb_fast_threshold <= 100, "orb_fast_threshold",
            "in [1, 100]");
  r.require(c.lk_window_px >= 5 && c.lk_window_px <= 61 && c.lk_window_px % 2 == 1, "lk_window_px",
            "odd, in [5, 61]");
  r.require(c.lk_levels >= 0 && c.lk_levels <= 6, "lk_levels", "in [0, 6]");
  r.require(c.lk_iterations >= 1, "lk_iterations", ">= 1");
  r.require(c.lk_epsilon > 0.0, "lk_epsilon", "> 0");
  r.require(c.min_tracks >= 10, "min_tracks", ">= 10");
  r.require(c.target_tracks >= c.min_tracks, "target_tracks", ">= min_tracks");
  r.require(c.min_keypoint_distance_px >= 0.0, "min_keypoint_distance_px", ">= 0");
  r.require(c.image_border_px >= 0.0, "image_border_px", ">= 0");
}

template <typename Visitor>
static void fields(Visitor& v, DepthConfig& c) {
  v.field("min_m", c.min_m);
  v.field("max_m", c.max_m);
  v.field("max_edge_jump", c.max_edge_jump);
  v.field("compensate_time_offset", c.compensate_time_offset);
}

static void check(ConfigReader& r, const DepthConfig& c) {
  r.require(c.min_m > 0.0 && c.min_m < c.max_m, "min_m", "> 0 and < max_m");
  r.require(c.max_m <= 20.0, "max_m", "<= 20");
  r.require(c.max_edge_jump > 0.0, "max_edge_jump", "> 0");
}

template <typename Visitor>
static void fields(Visitor& v, RansacConfig& c) {
  v.field("hypotheses", c.hypotheses);
  v.field("block_size", c.block_size);
  v.field("inlier_distance_m", c.inlier_distance_m);
  v.field("min_inlier_ratio", c.min_inlier_ratio);
  v.field("min_inliers", c.min_inliers);
  v.field("refine_rounds", c.refine_rounds);
}

static void check(ConfigReader& r, const RansacConfig& c) {
  r.require(c.hypotheses >= 1 && c.hypotheses <= 100000, "hypotheses", "in [1, 100000]");
  r.require(c.block_size >= 1, "block_size", ">= 1");
  r.require(c.inlier_distance_m > 0.0, "inlier_distance_m", "> 0");
  r.require(c.min_inlier_ratio >= 0.0 && c.min_inlier_ratio <= 1.0, "min_inlier_ratio",
            "in [0, 1]");
  r.require(c.min_inliers >= 3, "min_inliers", ">= 3");
  r.require(c.refine_rounds >= 0, "refine_rounds", ">= 0");
}

template <typename Visitor>
static void fields(Visitor& v, PoseRefinementConfig& c) {
  v.field("max_iterations", c.max_iterations);
  v.field("huber_threshold", c.huber_threshold);
  v.field("outlier_chi2", c.outlier_chi2);
  v.field("min_matches", c.min_matches);
  v.field("min_inlier_share", c.min_inlier_share);
  v.field("blurred_min_inlier_share", c.blurred_min_inlier_share);
}

static void check(ConfigReader& r, const PoseRefinementConfig& c) {
  r.require(c.max_iterations >= 1, "max_iterations", ">= 1");
  r.require(c.huber_threshold > 0.0, "huber_threshold", "> 0");
  r.require(c.outlier_chi2 > 0.0, "outlier_chi2", "> 0");
  r.require(c.min_matches >= 3, "min_matches", ">= 3");
  r.require(c.min_inlier_share >= 0.0 && c.min_inlier_share < 1.0, "min_inlier_share", "in [0, 1)");
  r.require(c.blurred_min_inlier_share >= 0.0 && c.blurred_min_inlier_share < 1.0,
            "blurred_min_inlier_share", "in [0, 1)");
}

template <typename Visitor>
static void fields(Visitor& v, GuidedMatchingConfig& c) {
  v.field("search_radius_px", c.search_radius_px);
  v.field("search_sphere_m", c.search_sphere_m);
  v.field("max_hamming", c.max_hamming);
  v.field("ratio", c.ratio);
  v.field("octave_tolerance", c.octave_tolerance);
  v.field("max_depth_m", c.max_depth_m);
}

static void check(ConfigReader& r, const GuidedMatchingConfig& c) {
  r.require(c.search_radius_px > 0.0, "search_radius_px", "> 0");
  r.require(c.search_sphere_m > 0.0, "search_sphere_m", "> 0");
  r.require(c.max_hamming >= 0 && c.max_hamming <= 256, "max_hamming", "in [0, 256]");
  r.require(c.ratio > 0.0 && c.ratio <= 1.0, "ratio", "in (0, 1]");
  r.require(c.octave_tolerance >= 0, "octave_tolerance", ">= 0");
  r.require(c.max_depth_m > 0.0, "max_depth_m", "> 0");
}

template <typename Visitor>
static void fields(Visitor& v, KeyframeConfig& c) {
  v.field("min_covisibility", c.min_covisibility);
  v.field("max_translation_m", c.max_translation_m);
  v.field("max_rotation_deg", c.max_rotation_deg);
  v.field("max_frames_between", c.max_frames_between);
  v.field("reuse_on_revisit", c.reuse_on_revisit);
  v.field("revisit_max_translation_m", c.revisit_max_translation_m);
  v.field("revisit_max_rotation_deg", c.revisit_max_rotation_deg);
  v.field("revisit_min_covisibility", c.revisit_min_covisibility);
}

static void check(ConfigReader& r, const KeyframeConfig& c) {
  r.require(c.min_covisibility >= 0.0 && c.min_covisibility <= 1.0, "min_covisibility",
            "in [0, 1]");
  r.require(c.max_translation_m > 0.0, "max_translation_m", "> 0");
  r.require(c.max_rotation_deg > 0.0, "max_rotation_deg", "> 0");
  r.require(c.max_frames_between >= 1, "max_frames_between", ">= 1");
  r.require(c.revisit_max_translation_m >= 0.0, "revisit_max_translation_m", ">= 0");
  r.require(c.revisit_max_rotation_deg >= 0.0, "revisit_max_rotation_deg", ">= 0");
  r.require(c.revisit_min_covisibility >= 0.0 && c.revisit_min_covisibility <= 1.0,
            "revisit_min_covisibility", "in [0, 1]");
}

template <typename Visitor>
static void fields(Visitor& v, KeyframeBuilderConfig& c) {
  v.field("max_new_features", c.max_new_features);
  v.field("pose_edge_below_measurements", c.pose_edge_below_measurements);
  v.field("min_new_feature_distance_m", c.min_new_feature_distance_m);
}

static void check(ConfigReader& r, const KeyframeBuilderConfig& c) {
  r.require(c.max_new_features >= 0, "max_new_features", ">= 0");
  r.require(c.pose_edge_below_measurements >= 0, "pose_edge_below_measurements", ">= 0");
  r.require(c.min_new_feature_distance_m >= 0.0, "min_new_feature_distance_m", ">= 0");
}

// A descriptor pose's settings, as keys of the section that uses it.
template <typename Visitor>
static void fields(Visitor& v, DescriptorPoseConfig& c) {
  v.field("max_hamming", c.max_hamming);
  v.field("ratio", c.ratio);
  v.field("hypotheses", c.hypotheses);
  v.field("min_inliers", c.min_inliers);
  v.field("inlier_distance_m", c.inlier_distance_m);
}

static void check(ConfigReader& r, const DescriptorPoseConfig& c) {
  r.require(c.max_hamming >= 0 && c.max_hamming <= 256, "max_hamming", "in [0, 256]");
  r.require(c.ratio > 0.0 && c.ratio <= 1.0, "ratio", "in (0, 1]");
  r.require(c.hypotheses >= 1, "hypotheses", ">= 1");
  r.require(c.min_inliers >= 3, "min_inliers", ">= 3");
  r.require(c.inlier_distance_m > 0.0, "inlier_distance_m", "> 0");
}

template <typename Visitor>
static void fields(Visitor& v, RelocalizationConfig& c) {
  v.field("enabled", c.enabled);
  fields(v, c.search);
  v.field("reanchor_below_map_matches", c.reanchor_below_map_matches);
}

static void check(ConfigReader& r, const RelocalizationConfig& c) {
  check(r, c.search);
  r.require(c.reanchor_below_map_matches >= 0, "reanchor_below_map_matches", ">= 0");
}

template <typename Visitor>
static void fields(Visitor& v, LoopClosureConfig& c) {
  v.field("enabled", c.enabled);
  v.field("threaded", c.threaded);
  v.field("vocabulary_words", c.vocabulary_words);
  v.field("training_keyframes", c.training_keyframes);
  v.field("min_keyframe_gap", c.min_keyframe_gap);
  v.field("min_score", c.min_score);
  v.field("candidates", c.candidates);
  v.field("max_covisibility", c.max_covisibility);
  fields(v, c.verification);
}

static void check(ConfigReader& r, const LoopClosureConfig& c) {
  r.require(c.vocabulary_words >= 2, "vocabulary_words", ">= 2");
  r.require(c.training_keyframes >= 1, "training_keyframes", ">= 1");
  r.require(c.min_keyframe_gap >= 1, "min_keyframe_gap", ">= 1");
  r.require(c.min_score >= 0.0 && c.min_score <= 1.0, "min_score", "in [0, 1]");
  r.require(c.candidates >= 1, "candidates", ">= 1");
  r.require(c.max_covisibility >= 0.0 && c.max_covisibility <= 1.0, "max_covisibility",
            "in [0, 1]");
  check(r, c.verification);
}

template <typename Visitor>
static void fields(Visitor& v, BlurGatingConfig& c) {
  v.field("enabled", c.enabled);
  v.field("min_relative_sharpness", c.min_relative_sharpness);
  v.field("window_frames", c.window_frames);
  v.field("max_deferred_frames", c.max_deferred_frames);
}

static void check(ConfigReader& r, const BlurGatingConfig& c) {
  r.require(c.min_relative_sharpness >= 0.0 && c.min_relative_sharpness <= 1.0,
            "min_relative_sharpness", "in [0, 1]");
  r.require(c.window_frames >= 1, "window_frames", ">= 1");
  r.require(c.max_deferred_frames >= 0, "max_deferred_frames", ">= 0");
}

template <typename Visitor>
static void fields(Visitor& v, DenseAlignmentConfig& c) {
  v.field("enabled", c.enabled);
  v.field("finest_level", c.finest_level);
  v.field("levels", c.levels);
  v.field("max_iterations", c.max_iterations);
  v.field("min_gradient", c.min_gradient);
  v.field("max_points", c.max_points);
  v.field("geometric", c.geometric);
  v.field("max_depth_m", c.max_depth_m);
  v.field("min_valid_share", c.min_valid_share);
  v.field("max_correction_m", c.max_correction_m);
  v.field("max_correction_deg", c.max_correction_deg);
  v.field("information_scale", c.information_scale);
  v.field("keyframe_edge_scale", c.keyframe_edge_scale);
  v.field("keyframe_edge_max_disagreement_m", c.keyframe_edge_max_disagreement_m);
  v.field("keyframe_edge_max_disagreement_deg", c.keyframe_edge_max_disagreement_deg);
}

static void check(ConfigReader& r, const DenseAlignmentConfig& c) {
  r.require(c.finest_level >= 0 && c.finest_level <= 3, "finest_level", "in [0, 3]");
  r.require(c.levels >= 1 && c.finest_level + c.levels <= 6, "levels",
            ">= 1, finest_level + levels <= 6");
  r.require(c.max_iterations >= 1, "max_iterations", ">= 1");
  r.require(c.min_gradient >= 0.0, "min_gradient", ">= 0");
  r.require(c.max_points >= 100, "max_points", ">= 100");
  r.require(c.max_depth_m > 0.1, "max_depth_m", "> 0.1");
  r.require(c.min_valid_share >= 0.0 && c.min_valid_share <= 1.0, "min_valid_share", "in [0, 1]");
  r.require(c.max_correction_m > 0.0, "max_correction_m", "> 0");
  r.require(c.max_correction_deg > 0.0, "max_correction_deg", "> 0");
  r.require(c.information_scale >= 0.0, "information_scale", ">= 0");
  r.require(c.keyframe_edge_scale >= 0.0, "keyframe_edge_scale", ">= 0");
  r.require(c.keyframe_edge_max_disagreement_m >= 0.0, "keyframe_edge_max_disagreement_m", ">= 0");
  r.require(c.keyframe_edge_max_disagreement_deg >= 0.0, "keyframe_edge_max_disagreement_deg",
            ">= 0");
}

Result<SlamConfig> SlamConfig::from_yaml(const YAML::Node& root) {
  std::vector<std::string> errors;
  SlamConfig config;
  ConfigReader r(root, "", &errors);
  r.field("seed", config.frontend.seed);
  load_checked_section(r, "tracker", config.frontend.tracker);
  load_checked_section(r, "depth", config.frontend.depth);
  load_checked_section(r, "ransac", config.frontend.ransac);
  load_checked_section(r, "refinement", config.frontend.refinement);
  load_checked_section(r, "matching", config.frontend.matching);
  load_checked_section(r, "dense", config.frontend.dense);
  load_checked_section(r, "keyframes", config.frontend.keyframes);
  load_checked_section(r, "keyframe_builder", config.frontend.keyframe_builder);
  load_checked_section(r, "relocalization", config.frontend.relocalization);
  load_checked_section(r, "blur_gating", config.frontend.blur_gating);
  load_checked_section(r, "loop_closure", config.frontend.loop_closure);
  ConfigReader backend = r.section("backend");
  config.backend.load(backend);
  r.reject_unknown_keys();
  if (Status s = config_status(errors); !s) return Result<SlamConfig>::failure(s.error());
  // One depth-noise model serves the front-end's information matrices and the
  // back-end alike.
  config.frontend.noise = config.backend.depth_noise;
  return config;
}

Result<SlamConfig> SlamConfig::load(const std::string& path) {
  return load_config_file<SlamConfig>(path);
}

std::string SlamConfig::to_yaml() const {
  YAML::Emitter e;
  e << YAML::BeginMap;
  e << YAML::Key << "seed" << YAML::Value << frontend.seed;
  emit_section(e, "tracker", frontend.tracker, YAML::Flow);
  emit_section(e, "depth", frontend.depth, YAML::Flow);
  emit_section(e, "ransac", frontend.ransac, YAML::Flow);
  emit_section(e, "refinement", frontend.refinement, YAML::Flow);
  emit_section(e, "matching", frontend.matching, YAML::Flow);
  emit_section(e, "dense", frontend.dense, YAML::Flow);
  emit_section(e, "keyframes", frontend.keyframes, YAML::Flow);
  emit_section(e, "keyframe_builder", frontend.keyframe_builder, YAML::Flow);
  emit_section(e, "relocalization", frontend.relocalization, YAML::Flow);
  emit_section(e, "blur_gating", frontend.blur_gating, YAML::Flow);
  emit_section(e, "loop_closure", frontend.loop_closure, YAML::Flow);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\nbackend: " + backend.to_string();
}

}  // namespace rgbd::slam

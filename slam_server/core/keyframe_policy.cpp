#include "slam_server/core/keyframe_policy.hpp"

#include <algorithm>
#include <unordered_set>

#include "common/sharpness.hpp"

namespace rgbd::slam {

KeyframePolicy::KeyframePolicy(Config config)
    : config_(std::move(config)), log_(get_logger("slam.keyframes")) {}

KeyframePolicy::Sharpness KeyframePolicy::judge_sharpness(const RgbdFrame& frame,
                                                          const cv::Mat& gray) {
  const BlurGatingConfig& bc = config_.blur_gating;
  // Scored here only for the gate (about 1 ms a frame); the agent's score,
  // when the frame has one, is reported either way.
  Sharpness s;
  s.score = frame.sharpness;
  if (!bc.enabled) return s;
  if (!(s.score > 0.0f)) s.score = sharpness_score(gray);
  recent_sharpness_.push_back(s.score);
  while (static_cast<int>(recent_sharpness_.size()) > bc.window_frames)
    recent_sharpness_.pop_front();
  const float reference = *std::max_element(recent_sharpness_.begin(), recent_sharpness_.end());
  s.blurred = s.score < bc.min_relative_sharpness * reference;
  return s;
}

KeyframeDecision KeyframePolicy::decide(TrackingStatus status, bool blurred, const Pose& T_kf_cam,
                                        double covisibility, int tracks) {
  const KeyframeConfig& kc = config_.keyframes;
  ++frames_since_keyframe_;
  KeyframeDecision d;
  d.needed =
      status != TrackingStatus::kLost &&
      (covisibility < kc.min_covisibility || T_kf_cam.translation().norm() > kc.max_translation_m ||
       rotation_deg(T_kf_cam) > kc.max_rotation_deg || tracks < config_.min_tracks ||
       frames_since_keyframe_ >= kc.max_frames_between);
  // A blurred frame does not become a keyframe; the next sharp one will
  // (or, after max_deferred_frames, whichever comes).
  d.deferred = d.needed && blurred && deferred_frames_ < config_.blur_gating.max_deferred_frames;
  deferred_frames_ = d.deferred ? deferred_frames_ + 1 : 0;
  return d;
}

std::optional<KeyframeId> KeyframePolicy::revisited(const TrackingMap& map, const Pose& T_world_cam,
                                                    const Tracks& tracks) const {
  const KeyframeConfig& kc = config_.keyframes;
  if (!kc.reuse_on_revisit || static_cast<int>(tracks.size()) < config_.min_tracks)
    return std::nullopt;
  const std::unordered_set<FeatureId> tracked = tracked_features(tracks);
  KeyframeId best = 0;
  double best_covisibility = -1.0;
  int near = 0;
  for (const auto& [id, T_world_kf] : map.T_world_kf) {
    const Pose T_kf_cam = T_world_kf.inverse() * T_world_cam;
    if (T_kf_cam.translation().norm() > kc.revisit_max_translation_m ||
        rotation_deg(T_kf_cam) > kc.revisit_max_rotation_deg)
      continue;
    const auto features = map.keyframe_features.find(id);
    if (features == map.keyframe_features.end() || features->second.empty()) continue;
    ++near;
    int seen = 0;
    for (FeatureId f : features->second) seen += tracked.count(f) ? 1 : 0;
    const double covisibility = static_cast<double>(seen) / features->second.size();
    if (covisibility > best_covisibility) {
      best = id;
      best_covisibility = covisibility;
    }
  }
  if (near > 0 && best_covisibility < kc.revisit_min_covisibility) {
    log_->debug("no revisit: {} keyframes near, best covisibility {:.2f} (keyframe {})", near,
                best_covisibility, best);
    return std::nullopt;
  }
  return near > 0 ? std::optional<KeyframeId>(best) : std::nullopt;
}

}  // namespace rgbd::slam

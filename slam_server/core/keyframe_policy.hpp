#pragma once

#include <deque>
#include <memory>
#include <optional>

#include <opencv2/core.hpp>

#include "common/logging.hpp"
#include "common/types.hpp"
#include "slam_server/core/frame_result.hpp"
#include "slam_server/core/tracking_map.hpp"
#include "slam_server/core/tracks.hpp"

namespace rgbd::slam {

// When a frame becomes a keyframe.
struct KeyframeConfig {
  double min_covisibility = 0.7;  // share of the last keyframe's measured features still tracked
  double max_translation_m = 0.10;
  double max_rotation_deg = 8.0;
  int max_frames_between = 15;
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

// What the frame needs: a keyframe, and whether the blur gate defers it.
struct KeyframeDecision {
  bool needed = false;
  bool deferred = false;  // needed, but the frame is blurred: wait for a sharp one
};

// The keyframe policy stage: the need for a keyframe (covisibility with the
// last keyframe, motion, track count, time), its deferral on blurred frames,
// and revisits of an existing keyframe. Owns the blur gate's window and the
// frame counts since the last keyframe.
class KeyframePolicy {
 public:
  struct Config {
    KeyframeConfig keyframes;
    BlurGatingConfig blur_gating;
    int min_tracks = 150;  // fewer tracks call for a keyframe (tracker.min_tracks)
  };
  explicit KeyframePolicy(Config config);

  struct Sharpness {
    float score = 0.0f;  // the agent's, else computed for the gate (0: neither)
    bool blurred = false;
  };
  // Scores the frame (its own score, or computed from gray when the gate
  // needs one) against the sharpest of the recent frames.
  Sharpness judge_sharpness(const RgbdFrame& frame, const cv::Mat& gray);

  // covisibility: share of the last keyframe's features the frame still
  // tracks; T_kf_cam: the frame relative to that keyframe.
  KeyframeDecision decide(TrackingStatus status, bool blurred, const Pose& T_kf_cam,
                          double covisibility, int tracks);

  // The existing keyframe the frame at T_world_cam revisits, if any.
  std::optional<KeyframeId> revisited(const TrackingMap& map, const Pose& T_world_cam,
                                      const Tracks& tracks) const;

  // A keyframe was made or revisited: the count since the last one restarts.
  void keyframe_taken() { frames_since_keyframe_ = 0; }

 private:
  const Config config_;
  std::shared_ptr<spdlog::logger> log_;
  std::deque<float> recent_sharpness_;  // the blur gate's window
  int deferred_frames_ = 0;             // frames since a keyframe was first deferred
  int frames_since_keyframe_ = 0;
};

}  // namespace rgbd::slam

#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "common/robot_description.hpp"
#include "common/sim/camera_path.hpp"
#include "common/sim/sensor_effects.hpp"
#include "common/sim/synthetic_scene.hpp"
#include "common/sources/frame_source.hpp"

namespace rgbd {

// Frames rendered from the synthetic room along a scene's camera path, at 30
// Hz, with optional depth noise and motion blur; the ground truth is exact.
// The default input of the system and of the accuracy tests.
//
// The walking scenes ("messor_*", see CameraPath and walking_gait) render the
// walking-robot lab (SyntheticScene::make_mockup) and blur every frame by
// the gait's own motion: the blur length is the RMS image motion (pixels,
// image_motion_length over the depth of the frame's view) between the start
// and the end of a kWalkExposureS (20 ms) exposure centred on the frame's
// time, times gait_blur; the direction is image_motion_direction's over the
// same motion; depth is smeared and dropped (DepthBlur::kSmearAndDrop). So
// the blur follows the angular rate and the image speed: long mid-swing,
// short in the support phase.
class SyntheticSource : public FrameSource {
 public:
  struct Options {
    std::string scene = "desk";  // see scene_names() and CameraPath
    size_t frames = 300;         // length of the stream, 1 .. 1'000'000 (see default_frames)
    uint64_t seed = 1;           // textures, path phases and noise
    double noise = 0.0;          // depth noise sigma at 1 m (metres), grows with z^2; 0 = off
    // Fixed motion blur length (pixels) along the image motion, 0 .. 64; 0 =
    // off. In the walking scenes a length > 0 replaces the gait blur.
    double blur = 0.0;
    // The walking scenes: scale of the gait blur (1 = a 20 ms exposure), 0 ..
    // 4; 0 = off (sharp frames, for comparison).
    double gait_blur = 1.0;
    std::string camera_preset = "synthetic";  // intrinsics (see camera_preset_names())
  };

  // Builds the scene (textures take ~0.2 s, the walking lab's ~0.3 s); fails on an unknown scene or
  // preset, or an out-of-range value, with the reason.
  static Result<std::unique_ptr<SyntheticSource>> open(const Options& options);

  // The next frame, or the end after options.frames frames.
  SourceItem next() override;
  const CameraIntrinsics& camera() const override { return camera_; }
  std::optional<size_t> size_hint() const override { return options_.frames; }
  std::string describe() const override;

  // Renders frame index (0-based) without moving the stream; any thread.
  Result<RgbdFrame> render_frame(size_t index) const;
  // T_world_cam of every frame, stamped like the frames.
  const Trajectory& groundtruth() const { return groundtruth_; }
  const Options& options() const { return options_; }
  const SyntheticScene& scene() const { return scene_; }

  const CameraPath& path() const { return path_; }
  // The blur length (pixels) render_frame applies to frame index: options.blur
  // when set, else the gait blur of a walking scene (0 with gait_blur 0), else
  // 0. Cheap (a 16 x 12 depth probe, well under a millisecond); any thread.
  Result<double> blur_px(size_t index) const;

  // The scene names open() accepts.
  static std::vector<std::string> scene_names();
  // A scene's natural length in frames: 300 for "desk" and "rotation", three
  // laps for the walking scenes (3062, 6463 and 9307 frames: 102, 215 and
  // 310 s, so that places are revisited twice); 300 for an unknown name.
  static size_t default_frames(const std::string& scene);
  // The robot a scene's camera rides on (the walking scenes: Messor II's
  // mounting, base level on average); nothing for the hand-held scenes.
  static std::optional<RobotDescription> robot(const std::string& scene);
  // Laps in default_frames of a walking scene.
  static constexpr int kWalkDefaultLaps = 3;

 private:
  SyntheticSource() = default;

  Options options_;
  CameraIntrinsics camera_;
  SyntheticScene scene_;
  CameraPath path_;
  Trajectory groundtruth_;
  size_t next_index_ = 0;
};

}  // namespace rgbd

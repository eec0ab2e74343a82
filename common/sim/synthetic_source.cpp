#include "common/sim/synthetic_source.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "common/sim/gait_blur.hpp"

namespace rgbd {

using sim::exposure_motion;
using sim::exposure_motion_px;

std::vector<std::string> SyntheticSource::scene_names() {
  return {"desk", "rotation", "messor_tripod95", "messor_tripod45", "messor_crawl"};
}

std::optional<RobotDescription> SyntheticSource::robot(const std::string& scene) {
  if (!walking_gait(scene)) return std::nullopt;
  return walking_robot_description(kWalkCameraHeightM, kWalkTiltDeg);
}

size_t SyntheticSource::default_frames(const std::string& scene) {
  const std::optional<HexapodGait> gait = walking_gait(scene);
  if (!gait) return 300;
  return static_cast<size_t>(
      std::lround(kWalkDefaultLaps * walking_lap_length_m() / gait->speed_mps * kSyntheticRateHz));
}

Result<std::unique_ptr<SyntheticSource>> SyntheticSource::open(const Options& options) {
  using R = Result<std::unique_ptr<SyntheticSource>>;
  auto path = CameraPath::make(options.scene, options.seed);
  if (!path) return R::failure(path.error());
  if (options.frames < 1 || options.frames > 1'000'000)
    return R::failure("synthetic source: frames must be in 1..1000000, got " +
                      std::to_string(options.frames));
  if (!std::isfinite(options.noise) || options.noise < 0.0 || options.noise > 0.05)
    return R::failure("synthetic source: noise (sigma at 1 m, metres) must be in [0, 0.05], got " +
                      std::to_string(options.noise));
  if (!std::isfinite(options.blur) || options.blur < 0.0 || options.blur > 64.0)
    return R::failure("synthetic source: blur (pixels) must be in [0, 64], got " +
                      std::to_string(options.blur));
  if (!std::isfinite(options.gait_blur) || options.gait_blur < 0.0 || options.gait_blur > 4.0)
    return R::failure("synthetic source: gait blur (a scale) must be in [0, 4], got " +
                      std::to_string(options.gait_blur));
  auto camera = load_camera(options.camera_preset);
  if (!camera) return R::failure(camera.error());

  std::unique_ptr<SyntheticSource> source(new SyntheticSource());
  source->options_ = options;
  source->camera_ = *camera;
  source->scene_ = path->gait() ? SyntheticScene::make_mockup(options.seed)
                                : SyntheticScene::make_room(options.seed);
  source->path_ = *path;
  source->groundtruth_.reserve(options.frames);
  for (size_t i = 0; i < options.frames; ++i)
    source->groundtruth_.push_back({synthetic_stamp_ns(i), path->pose_at(synthetic_time_s(i))});
  return source;
}

Result<RgbdFrame> SyntheticSource::render_frame(size_t index) const {
  if (index >= groundtruth_.size())
    return Result<RgbdFrame>::failure("synthetic frame " + std::to_string(index) +
                                      " is beyond the stream's " +
                                      std::to_string(groundtruth_.size()) + " frames");
  const Pose& T_world_cam = groundtruth_[index].T_world_cam;
  auto images = scene_.render(camera_, T_world_cam);
  if (!images) return Result<RgbdFrame>::failure(images.error());
  RgbdFrame frame;
  frame.sequence = index;
  frame.stamp_ns = groundtruth_[index].stamp_ns;
  frame.depth_stamp_ns = frame.stamp_ns;
  frame.depth_units_per_metre = camera_.depth_units_per_metre;
  frame.color = images->color;
  frame.depth = images->depth;
  if (options_.blur > 0.0) {
    // Blur along the motion since the previous frame (the next one for frame 0).
    const size_t other = index > 0 ? index - 1 : std::min(index + 1, groundtruth_.size() - 1);
    const Pose T_other_cur = groundtruth_[other].T_world_cam.inverse() * T_world_cam;
    const Eigen::Vector2d direction =
        image_motion_direction(camera_, frame.depth, frame.depth_units_per_metre, T_other_cur);
    apply_motion_blur(frame.color, frame.depth, options_.blur, direction);
  } else if (path_.gait() && options_.gait_blur > 0.0) {
    const double t_s = synthetic_time_s(index);
    auto length = exposure_motion_px(scene_, camera_, path_, t_s);
    if (!length) return Result<RgbdFrame>::failure(length.error());
    const Eigen::Vector2d direction = image_motion_direction(
        camera_, frame.depth, frame.depth_units_per_metre, exposure_motion(path_, t_s));
    apply_motion_blur(frame.color, frame.depth, options_.gait_blur * *length, direction,
                      DepthBlur::kSmearAndDrop);
  }
  if (options_.noise > 0.0) {
    const uint64_t noise_seed = options_.seed * 0x9E3779B97F4A7C15ULL + index + 1;
    add_depth_noise(frame.depth, frame.depth_units_per_metre, options_.noise, noise_seed);
  }
  return frame;
}

Result<double> SyntheticSource::blur_px(size_t index) const {
  if (index >= groundtruth_.size())
    return Result<double>::failure("synthetic frame " + std::to_string(index) +
                                   " is beyond the stream's " +
                                   std::to_string(groundtruth_.size()) + " frames");
  if (options_.blur > 0.0) return options_.blur;
  if (!path_.gait() || options_.gait_blur <= 0.0) return 0.0;
  auto length = exposure_motion_px(scene_, camera_, path_, synthetic_time_s(index));
  if (!length) return length;
  return options_.gait_blur * *length;
}

SourceItem SyntheticSource::next() {
  if (next_index_ >= groundtruth_.size()) return SourceItem::end();
  auto frame = render_frame(next_index_++);
  if (!frame) return SourceItem::bad(frame.error());
  return SourceItem::of(std::move(*frame));
}

std::string SyntheticSource::describe() const {
  std::ostringstream out;
  out << "synthetic scene '" << options_.scene << "' (" << options_.frames << " frames, seed "
      << options_.seed << ", noise " << options_.noise << " m at 1 m, blur ";
  if (path_.gait() && options_.blur <= 0.0 && options_.gait_blur > 0.0) {
    out << "of the " << path_.gait()->name << " gait x " << options_.gait_blur << ")";
  } else {
    out << options_.blur << " px)";
  }
  return out.str();
}

}  // namespace rgbd

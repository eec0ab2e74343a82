#include "common/sources/tum_folder_source.hpp"

#include <algorithm>
#include <filesystem>
#include <future>

#include <opencv2/imgcodecs.hpp>

namespace rgbd {

namespace fs = std::filesystem;

Eigen::Vector3d kinect_accelerometer_to_camera(const Eigen::Vector3d& a) {
  return Eigen::Vector3d(-a.x(), -a.y(), a.z());
}

std::string camera_preset_for_folder(const std::string& folder) {
  const std::string name = fs::path(folder).lexically_normal().filename().string() + "/" +
                           fs::path(folder).lexically_normal().parent_path().filename().string();
  for (const char* preset : {"freiburg1", "freiburg2", "freiburg3"}) {
    if (name.find(preset) != std::string::npos) return preset;
  }
  return "kinect";
}

Result<std::unique_ptr<TumFolderSource>> TumFolderSource::open(const std::string& folder,
                                                               const Options& options) {
  using R = Result<std::unique_ptr<TumFolderSource>>;
  if (!fs::is_directory(folder)) return R::failure("dataset folder '" + folder + "' not found");
  for (const char* list : {"rgb.txt", "depth.txt"}) {
    if (!fs::is_regular_file(fs::path(folder) / list))
      return R::failure("dataset folder '" + folder + "' has no " + list);
  }
  auto colors = read_file_list((fs::path(folder) / "rgb.txt").string());
  if (!colors) return R::failure(colors.error());
  auto depths = read_file_list((fs::path(folder) / "depth.txt").string());
  if (!depths) return R::failure(depths.error());
  if (colors->empty()) return R::failure("dataset folder '" + folder + "': rgb.txt lists no frame");

  const std::string preset_name =
      options.camera_preset == "auto" ? camera_preset_for_folder(folder) : options.camera_preset;
  auto camera = load_camera(preset_name);
  if (!camera) return R::failure(camera.error());

  std::unique_ptr<TumFolderSource> source(new TumFolderSource());
  source->folder_ = folder;
  source->camera_ = *camera;

  std::vector<StampedFile> sorted_depth = *depths;
  std::sort(sorted_depth.begin(), sorted_depth.end(),
            [](const StampedFile& a, const StampedFile& b) { return a.stamp_ns < b.stamp_ns; });
  for (const StampedFile& color : *colors) {
    Pair pair;
    pair.color = color;
    auto it =
        std::lower_bound(sorted_depth.begin(), sorted_depth.end(), color.stamp_ns,
                         [](const StampedFile& d, int64_t stamp) { return d.stamp_ns < stamp; });
    int64_t best_dt = INT64_MAX;
    for (auto candidate : {it, it == sorted_depth.begin() ? it : std::prev(it)}) {
      if (candidate == sorted_depth.end()) continue;
      const int64_t dt = std::llabs(candidate->stamp_ns - color.stamp_ns);
      if (dt < best_dt) {
        best_dt = dt;
        pair.depth = *candidate;
      }
    }
    pair.has_depth = best_dt <= options.max_pair_dt_ns;
    source->pairs_.push_back(pair);
  }
  const fs::path accelerometer = fs::path(folder) / "accelerometer.txt";
  if (options.use_accelerometer && fs::is_regular_file(accelerometer)) {
    auto samples = read_accelerometer(accelerometer.string());
    if (!samples) return R::failure(samples.error());
    for (AccelerometerSample& sample : *samples)
      sample.specific_force = kinect_accelerometer_to_camera(sample.specific_force);
    std::sort(samples->begin(), samples->end(),
              [](const AccelerometerSample& a, const AccelerometerSample& b) {
                return a.stamp_ns < b.stamp_ns;
              });
    source->accelerometer_ = std::move(*samples);
    source->accelerometer_window_ns_ = options.accelerometer_window_ns;
  }
  return source;
}

SourceItem TumFolderSource::next() {
  if (next_index_ >= pairs_.size()) return SourceItem::end();
  const size_t index = next_index_++;
  const Pair& pair = pairs_[index];
  if (!pair.has_depth)
    return SourceItem::bad("colour frame " + format_stamp(pair.color.stamp_ns) +
                           " has no depth frame within the pairing window");
  const std::string color_path = (fs::path(folder_) / pair.color.path).string();
  const std::string depth_path = (fs::path(folder_) / pair.depth.path).string();
  RgbdFrame frame;
  frame.sequence = index;
  frame.stamp_ns = pair.color.stamp_ns;
  frame.depth_stamp_ns = pair.depth.stamp_ns;
  frame.depth_units_per_metre = camera_.depth_units_per_metre;
  // The two PNGs decode in parallel: decoding is most of a frame's cost.
  auto color = std::async(std::launch::async,
                          [&color_path] { return cv::imread(color_path, cv::IMREAD_COLOR); });
  frame.depth = cv::imread(depth_path, cv::IMREAD_ANYDEPTH);
  frame.color = color.get();
  if (frame.color.empty()) return SourceItem::bad("cannot read colour image '" + color_path + "'");
  if (frame.depth.empty() || frame.depth.type() != CV_16UC1)
    return SourceItem::bad("cannot read 16-bit depth image '" + depth_path + "'");
  if (!accelerometer_.empty()) {
    auto it = std::lower_bound(
        accelerometer_.begin(), accelerometer_.end(), frame.stamp_ns - accelerometer_window_ns_,
        [](const AccelerometerSample& a, int64_t stamp) { return a.stamp_ns < stamp; });
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (; it != accelerometer_.end() && it->stamp_ns <= frame.stamp_ns + accelerometer_window_ns_;
         ++it, ++n)
      sum += it->specific_force;
    if (n > 0) frame.specific_force_cam = sum / n;
  }
  if (frame.color.cols != camera_.width || frame.color.rows != camera_.height ||
      frame.depth.size() != frame.color.size())
    return SourceItem::bad("image size of frame " + format_stamp(frame.stamp_ns) +
                           " does not match the camera");
  return SourceItem::of(std::move(frame));
}

std::string TumFolderSource::describe() const {
  return "TUM folder '" + folder_ + "' (" + std::to_string(pairs_.size()) + " frames" +
         (accelerometer_.empty()
              ? std::string()
              : ", " + std::to_string(accelerometer_.size()) + " accelerometer samples") +
         ")";
}

}  // namespace rgbd

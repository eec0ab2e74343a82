#pragma once

#include <memory>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "common/sources/frame_source.hpp"
#include "common/tum_io.hpp"

namespace rgbd {

// Reads a TUM RGB-D folder (rgb.txt, depth.txt, PNG images). Every colour frame
// is paired with the depth frame nearest in time; one without a depth frame
// within max_pair_dt_ns, or with an unreadable image, is a bad frame.
class TumFolderSource : public FrameSource {
 public:
  struct Options {
    std::string camera_preset = "auto";  // "auto": freiburgN from the folder name, else kinect
    int64_t max_pair_dt_ns = 20'000'000;
    // accelerometer.txt, when the folder has one: each frame gets the mean
    // of the samples within this many ns of its colour stamp.
    bool use_accelerometer = true;
    int64_t accelerometer_window_ns = 16'666'667;
  };

  // Fails with a clear reason when the folder or its lists are missing or bad.
  static Result<std::unique_ptr<TumFolderSource>> open(const std::string& folder,
                                                       const Options& options);
  static Result<std::unique_ptr<TumFolderSource>> open(const std::string& folder) {
    return open(folder, Options{});
  }

  SourceItem next() override;
  const CameraIntrinsics& camera() const override { return camera_; }
  std::optional<size_t> size_hint() const override { return pairs_.size(); }
  // Samples read from accelerometer.txt (0 without one).
  size_t accelerometer_samples() const { return accelerometer_.size(); }
  std::string describe() const override;

  // Colour/depth pairs in order; depth index -1 where none is near enough.
  struct Pair {
    StampedFile color;
    StampedFile depth;
    bool has_depth = false;
  };
  const std::vector<Pair>& pairs() const { return pairs_; }

 private:
  TumFolderSource() = default;

  std::string folder_;
  CameraIntrinsics camera_;
  std::vector<Pair> pairs_;
  size_t next_index_ = 0;
  std::vector<AccelerometerSample> accelerometer_;  // by time, in the colour camera's axes
  int64_t accelerometer_window_ns_ = 0;
};

// TUM's accelerometer.txt holds the Kinect's accelerometer in its own axes:
// x left, y up, z ahead of the colour camera (180 deg about the optical
// axis from the camera's x right, y down). Of the eight sign choices, this
// one, a rotation, agrees best with the ground truth's up on fr1_xyz frames
// 0-199 (mean 5.1 deg; the next best, a mirror, 6.5 deg).
Eigen::Vector3d kinect_accelerometer_to_camera(const Eigen::Vector3d& a);

// The preset a TUM folder's name implies ("...freiburg2..." -> freiburg2), or
// "kinect" when it names none.
std::string camera_preset_for_folder(const std::string& folder);

}  // namespace rgbd

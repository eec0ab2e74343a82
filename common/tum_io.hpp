#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "common/types.hpp"

namespace rgbd {

// Parses a TUM time stamp in seconds ("1305031102.175304") to nanoseconds
// exactly, without going through a double.
Result<int64_t> parse_stamp(const std::string& text);
// Formats nanoseconds as seconds with 6 decimals, the TUM convention.
std::string format_stamp(int64_t stamp_ns);

// One line of rgb.txt / depth.txt: "timestamp filename".
struct StampedFile {
  int64_t stamp_ns = 0;
  std::string path;  // as written in the list, relative to the list's folder
};

// Reads a TUM file list; '#' lines are comments. Fails with the line number
// of the first malformed line.
Result<std::vector<StampedFile>> read_file_list(const std::string& path);

// Reads "timestamp tx ty tz qx qy qz qw" lines; quaternions are normalised.
Result<Trajectory> read_trajectory(const std::string& path);

// One line of accelerometer.txt: "timestamp ax ay az", m/s^2, in the
// sensor's own axes.
struct AccelerometerSample {
  int64_t stamp_ns = 0;
  Eigen::Vector3d specific_force = Eigen::Vector3d::Zero();
};
Result<std::vector<AccelerometerSample>> read_accelerometer(const std::string& path);

// Writes the trajectory in TUM format to a temporary file and renames it, so
// a crash never leaves half a file behind.
Status write_trajectory(const std::string& path, const Trajectory& trajectory,
                        const std::string& header_comment = "");

}  // namespace rgbd

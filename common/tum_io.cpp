#include "common/tum_io.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "common/file_io.hpp"

namespace rgbd {

Result<int64_t> parse_stamp(const std::string& text) {
  const auto fail = [&] { return Result<int64_t>::failure("bad time stamp '" + text + "'"); };
  if (text.empty()) return fail();
  // Stamps beyond int64_t nanoseconds (about 9.2e9 s) are refused.
  constexpr int64_t kMaxSeconds = std::numeric_limits<int64_t>::max() / 1'000'000'000LL;
  constexpr int64_t kMaxFracAtMaxSeconds = std::numeric_limits<int64_t>::max() % 1'000'000'000LL;
  size_t i = 0;
  int64_t seconds = 0;
  bool any_digit = false;
  for (; i < text.size() && text[i] != '.'; ++i) {
    if (text[i] < '0' || text[i] > '9') return fail();
    seconds = seconds * 10 + (text[i] - '0');
    if (seconds > kMaxSeconds) return fail();
    any_digit = true;
  }
  int64_t frac_ns = 0;
  if (i < text.size()) {
    ++i;  // the '.'
    int64_t scale = 100'000'000;
    for (; i < text.size(); ++i) {
      if (text[i] < '0' || text[i] > '9') return fail();
      frac_ns += (text[i] - '0') * scale;  // digits beyond 1 ns are dropped
      scale /= 10;
      any_digit = true;
    }
  }
  if (!any_digit) return fail();
  if (seconds == kMaxSeconds && frac_ns > kMaxFracAtMaxSeconds) return fail();
  return seconds * 1'000'000'000LL + frac_ns;
}

std::string format_stamp(int64_t stamp_ns) {
  // Rounded to the microsecond, halves away from zero; computed apart from
  // the remainder so that the ends of int64_t cannot overflow (frames from
  // the wire carry any stamp).
  int64_t rounded_us = stamp_ns / 1000;
  const int64_t rest = stamp_ns % 1000;
  if (rest >= 500) ++rounded_us;
  if (rest <= -500) --rounded_us;
  // The sign goes in front of the seconds, also for stamps in (-1 s, 0).
  const bool negative = rounded_us < 0;
  const uint64_t magnitude =
      negative ? 0 - static_cast<uint64_t>(rounded_us) : static_cast<uint64_t>(rounded_us);
  char buf[48];
  std::snprintf(buf, sizeof(buf), "%s%llu.%06llu", negative ? "-" : "",
                static_cast<unsigned long long>(magnitude / 1'000'000),
                static_cast<unsigned long long>(magnitude % 1'000'000));
  return buf;
}

namespace {

// Calls on_line(line_number, fields) for each non-comment, non-empty line.
template <typename OnLine>
Status for_each_record(const std::string& path, OnLine on_line) {
  std::ifstream in(path);
  if (!in) return Status::failure("cannot open '" + path + "': " + std::strerror(errno));
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream fields(line);
    std::vector<std::string> tokens;
    for (std::string t; fields >> t;) tokens.push_back(t);
    Status s = on_line(number, tokens);
    if (!s) return Status::failure(path + ":" + std::to_string(number) + ": " + s.error());
  }
  return Status::success();
}

// tokens[first .. first + n) as finite numbers into out.
Status parse_numbers(const std::vector<std::string>& tokens, size_t first, size_t n, double* out) {
  for (size_t k = 0; k < n; ++k) {
    const std::string& token = tokens[first + k];
    char* end = nullptr;
    out[k] = std::strtod(token.c_str(), &end);
    if (end == token.c_str() || *end != '\0' || !std::isfinite(out[k]))
      return Status::failure("bad number '" + token + "'");
  }
  return Status::success();
}

}  // namespace

Result<std::vector<StampedFile>> read_file_list(const std::string& path) {
  std::vector<StampedFile> files;
  Status s = for_each_record(path, [&](int, const std::vector<std::string>& t) {
    if (t.size() != 2) return Status::failure("expected 'timestamp filename'");
    auto stamp = parse_stamp(t[0]);
    if (!stamp) return Status::failure(stamp.error());
    files.push_back({*stamp, t[1]});
    return Status::success();
  });
  if (!s) return Result<std::vector<StampedFile>>::failure(s.error());
  return files;
}

Result<Trajectory> read_trajectory(const std::string& path) {
  Trajectory trajectory;
  Status s = for_each_record(path, [&](int, const std::vector<std::string>& t) {
    if (t.size() != 8) return Status::failure("expected 'timestamp tx ty tz qx qy qz qw'");
    auto stamp = parse_stamp(t[0]);
    if (!stamp) return Status::failure(stamp.error());
    double v[7];
    if (Status numbers = parse_numbers(t, 1, 7, v); !numbers) return numbers;
    Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (q.norm() < 1e-9) return Status::failure("zero quaternion");
    StampedPose pose;
    pose.stamp_ns = *stamp;
    pose.T_world_cam.setIdentity();
    pose.T_world_cam.linear() = q.normalized().toRotationMatrix();
    pose.T_world_cam.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    trajectory.push_back(pose);
    return Status::success();
  });
  if (!s) return Result<Trajectory>::failure(s.error());
  return trajectory;
}

Result<std::vector<AccelerometerSample>> read_accelerometer(const std::string& path) {
  std::vector<AccelerometerSample> samples;
  Status s = for_each_record(path, [&](int, const std::vector<std::string>& t) {
    if (t.size() != 4) return Status::failure("expected 'timestamp ax ay az'");
    auto stamp = parse_stamp(t[0]);
    if (!stamp) return Status::failure(stamp.error());
    AccelerometerSample sample;
    sample.stamp_ns = *stamp;
    if (Status numbers = parse_numbers(t, 1, 3, sample.specific_force.data()); !numbers)
      return numbers;
    samples.push_back(sample);
    return Status::success();
  });
  if (!s) return Result<std::vector<AccelerometerSample>>::failure(s.error());
  return samples;
}

Status write_trajectory(const std::string& path, const Trajectory& trajectory,
                        const std::string& header_comment) {
  std::ostringstream out;
  if (!header_comment.empty()) out << "# " << header_comment << "\n";
  out << "# timestamp tx ty tz qx qy qz qw\n";
  // %f prints every integer digit: a translation of 1e300 m takes 310
  // characters, so the line is sized to fit (a fixed buffer cut such lines).
  std::string line;
  for (const StampedPose& p : trajectory) {
    const Eigen::Vector3d t = p.T_world_cam.translation();
    Eigen::Quaterniond q(p.T_world_cam.linear());
    q.normalize();
    const char* format = " %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n";
    const int n =
        std::snprintf(nullptr, 0, format, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    line.assign(static_cast<size_t>(n > 0 ? n : 0) + 1, '\0');
    std::snprintf(line.data(), line.size(), format, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(),
                  q.w());
    line.pop_back();  // the terminating zero
    out << format_stamp(p.stamp_ns) << line;
  }
  return write_file_atomically(path, out.str());
}

}  // namespace rgbd

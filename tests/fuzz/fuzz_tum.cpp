// libFuzzer target for the TUM text formats (common/tum_io): the input is a
// file's bytes, read both as an rgb.txt / depth.txt list (read_file_list) and
// as a trajectory (read_trajectory); a trajectory that reads is written with
// write_trajectory and read back. The time-stamp helpers get the first
// token (parse_stamp) and the first eight bytes as a raw stamp
// (format_stamp, which also writes the stamps of frames from the wire).
//
// Properties: nothing crashes, overflows or throws; failures have a reason;
// stamps are never negative; rotations are orthonormal; a trajectory read
// and written reads back as the same poses (stamps to the microsecond the
// format keeps, translations to the 1e-9 it prints); a formatted stamp
// parses back to the stamp rounded to the microsecond.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string>
#include <system_error>

#include "common/tum_io.hpp"
#include "tests/fuzz/fuzz_util.hpp"

namespace {

namespace fs = std::filesystem;

// Rounded to the microsecond, larger stamps (the year 2262) leave int64_t.
constexpr int64_t kLargestRoundTripStamp = std::numeric_limits<int64_t>::max() - 1000;

const std::string& out_path() {
  static const std::string path = [] {
    char dir_template[] = "/tmp/fuzz_tum.XXXXXX";
    const char* dir = ::mkdtemp(dir_template);
    RGBD_FUZZ_CHECK(dir != nullptr, "mkdtemp");
    return std::string(dir) + "/trajectory.txt";
  }();
  return path;
}

// The stamp as format_stamp keeps it: rounded to the microsecond, halves
// away from zero (for 0 <= ns <= kLargestRoundTripStamp).
int64_t rounded_to_us(int64_t ns) {
  const int64_t us = ns / 1000;
  const int64_t rest = ns % 1000;
  if (rest >= 500) return (us + 1) * 1000;
  if (rest <= -500) return (us - 1) * 1000;
  return us * 1000;
}

void check_stamp_round_trip(int64_t stamp) {
  const std::string text = rgbd::format_stamp(stamp);
  if (stamp < 0) {
    // TUM stamps are positive and parse_stamp reads no sign, but a frame's
    // stamp may be anything: it must at least print as negative.
    RGBD_FUZZ_CHECK(stamp > -500 || text[0] == '-', std::to_string(stamp) + " -> " + text);
    return;
  }
  if (stamp > kLargestRoundTripStamp) return;
  auto back = rgbd::parse_stamp(text);
  RGBD_FUZZ_CHECK(back.ok(), text + ": " + back.error());
  RGBD_FUZZ_CHECK(*back == rounded_to_us(stamp), std::to_string(stamp) + " -> " + text);
}

void check_trajectory(const rgbd::Trajectory& trajectory) {
  for (const rgbd::StampedPose& p : trajectory) {
    RGBD_FUZZ_CHECK(p.stamp_ns >= 0, std::to_string(p.stamp_ns));
    RGBD_FUZZ_CHECK(p.T_world_cam.matrix().allFinite(), "non-finite pose");
    const Eigen::Matrix3d r = p.T_world_cam.linear();
    RGBD_FUZZ_CHECK((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-9,
                    "rotation not orthonormal");
    check_stamp_round_trip(p.stamp_ns);
    // The printed stamp of the year 2262 rounds past int64_t and cannot read back.
    if (p.stamp_ns > kLargestRoundTripStamp) return;
  }
  const rgbd::Status written = rgbd::write_trajectory(out_path(), trajectory, "fuzz");
  RGBD_FUZZ_CHECK(written.ok(), written.error());
  auto back = rgbd::read_trajectory(out_path());
  RGBD_FUZZ_CHECK(back.ok(), "written trajectory does not read back: " + back.error());
  RGBD_FUZZ_CHECK(back->size() == trajectory.size(), "pose count");
  for (size_t i = 0; i < trajectory.size(); ++i) {
    const rgbd::StampedPose& a = trajectory[i];
    const rgbd::StampedPose& b = (*back)[i];
    RGBD_FUZZ_CHECK(b.stamp_ns == rounded_to_us(a.stamp_ns), std::to_string(a.stamp_ns));
    const Eigen::Vector3d ta = a.T_world_cam.translation();
    const Eigen::Vector3d tb = b.T_world_cam.translation();
    const double tolerance = 1e-9 + 1e-15 * ta.lpNorm<Eigen::Infinity>();
    RGBD_FUZZ_CHECK((ta - tb).lpNorm<Eigen::Infinity>() <= tolerance, "translation");
    // Nine decimals per quaternion component.
    RGBD_FUZZ_CHECK((a.T_world_cam.linear() - b.T_world_cam.linear()).norm() < 1e-7, "rotation");
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  out_path();
  std::atexit([] {
    std::error_code ec;
    fs::remove_all(fs::path(out_path()).parent_path(), ec);
  });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static rgbd::fuzz::MemFile file("fuzz_tum.txt");
  const std::string& path = file.write(data, size);

  if (size >= 8) {
    int64_t raw = 0;
    std::memcpy(&raw, data, sizeof raw);
    check_stamp_round_trip(raw);
  }
  {
    std::istringstream text(std::string(reinterpret_cast<const char*>(data), size));
    std::string token;
    if (text >> token) {
      auto stamp = rgbd::parse_stamp(token);
      if (stamp) {
        RGBD_FUZZ_CHECK(*stamp >= 0, token);
        check_stamp_round_trip(*stamp);
      } else {
        RGBD_FUZZ_CHECK(!stamp.error().empty(), "a refusal without a reason");
      }
    }
  }

  auto files = rgbd::read_file_list(path);
  if (files) {
    for (const rgbd::StampedFile& f : *files) {
      RGBD_FUZZ_CHECK(f.stamp_ns >= 0 && !f.path.empty(), f.path);
    }
  } else {
    RGBD_FUZZ_CHECK(!files.error().empty(), "a refusal without a reason");
  }

  auto trajectory = rgbd::read_trajectory(path);
  if (trajectory) {
    check_trajectory(*trajectory);
  } else {
    RGBD_FUZZ_CHECK(!trajectory.error().empty(), "a refusal without a reason");
  }
  return 0;
}

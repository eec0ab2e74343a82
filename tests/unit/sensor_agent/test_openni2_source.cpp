// OpenNI2Source on the real recording ../shared/data/openni2/test.oni (12 depth
// + 12 colour frames, see its README), on damaged copies of it, and on this
// machine's absent camera. Every read loop is bounded in items and time.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "sensor_agent/openni2_source.hpp"
#include "tests/test_data.hpp"

namespace rgbd::agent {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const char kRecording[] = "openni2/test.oni";

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Everything a source gives until its end, at most max_items items.
struct Drained {
  std::vector<RgbdFrame> frames;
  std::vector<std::string> bad;
  bool ended = false;
};

Drained drain(OpenNI2Source& source, size_t max_items = 100) {
  Drained out;
  for (size_t i = 0; i < max_items; ++i) {
    SourceItem item = source.next();
    if (item.kind == SourceItem::Kind::kEnd) {
      out.ended = true;
      break;
    }
    if (item.kind == SourceItem::Kind::kBadFrame)
      out.bad.push_back(item.error);
    else
      out.frames.push_back(std::move(item.frame));
  }
  return out;
}

// A scratch folder for damaged copies, removed at the end of the test.
class ScratchDir {
 public:
  ScratchDir() {
    path_ = fs::temp_directory_path() /
            ("rgbd_openni2_test_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const std::string& path, const std::vector<char>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

OpenNI2Source::Options file_options(const std::string& path) {
  OpenNI2Source::Options options;
  options.uri = path;
  return options;
}

TEST(OpenNI2Source, StreamsTheRecordingOnceAndEnds) {
  RGBD_REQUIRE_DATA(kRecording);
  const auto start = Clock::now();
  auto source = OpenNI2Source::open(file_options(test::data_path(kRecording)));
  ASSERT_TRUE(source) << source.error();
  EXPECT_TRUE((*source)->is_file());
  ASSERT_TRUE((*source)->size_hint().has_value());
  EXPECT_EQ(*(*source)->size_hint(), 12u);

  // The streams are created and started together and read alternately, so the
  // file device hands out all 12 + 12 frames and every pair is found.
  Drained out = drain(**source);
  EXPECT_TRUE(out.ended);
  EXPECT_TRUE(out.bad.empty()) << out.bad.front();
  ASSERT_EQ(out.frames.size(), 12u);
  EXPECT_EQ((*source)->unpaired_color(), 0u);
  EXPECT_EQ((*source)->unpaired_depth(), 0u);

  for (size_t i = 0; i < out.frames.size(); ++i) {
    const RgbdFrame& f = out.frames[i];
    SCOPED_TRACE("frame " + std::to_string(i));
    EXPECT_EQ(f.sequence, i);
    EXPECT_EQ(f.color.type(), CV_8UC3);
    EXPECT_EQ(f.depth.type(), CV_16UC1);
    EXPECT_EQ(f.color.size(), cv::Size(640, 480));
    EXPECT_EQ(f.depth.size(), cv::Size(640, 480));
    EXPECT_EQ(f.depth_units_per_metre, 1000.0);
    // About three quarters of the pixels carry depth in every frame.
    const double valid = cv::countNonZero(f.depth) / 307200.0;
    EXPECT_GT(valid, 0.70);
    EXPECT_LT(valid, 0.80);
    // The recorded depth frames lag the colour ones by about 12 ms.
    EXPECT_NEAR((f.depth_stamp_ns - f.stamp_ns) / 1e6, 11.8, 0.5);
    if (i > 0) {
      EXPECT_GT(f.stamp_ns, out.frames[i - 1].stamp_ns);
      // 30 Hz: one frame period apart (stamps are the device's, not read time).
      EXPECT_NEAR((f.stamp_ns - out.frames[i - 1].stamp_ns) / 1e6, 33.34, 0.1);
    }
  }
  // The README's first frame: 234,942 of 307,200 pixels valid, 628 .. 4521 mm.
  const cv::Mat& depth0 = out.frames.front().depth;
  EXPECT_EQ(cv::countNonZero(depth0), 234942);
  double min_mm = 0.0;
  double max_mm = 0.0;
  cv::minMaxLoc(depth0, &min_mm, &max_mm, nullptr, nullptr, depth0 > 0);
  EXPECT_EQ(min_mm, 628.0);
  EXPECT_EQ(max_mm, 4521.0);
  // Colour timestamps 0 .. 366,719 us in the file, now in ns on a wall-clock base.
  EXPECT_EQ(out.frames.back().stamp_ns - out.frames.front().stamp_ns, 366'719'000);
  const int64_t now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  EXPECT_LT(std::llabs(out.frames.front().stamp_ns - now_ns), int64_t{60} * 1'000'000'000);

  // The end stays the end.
  EXPECT_EQ((*source)->next().kind, SourceItem::Kind::kEnd);
  EXPECT_LT(seconds_since(start), 10.0);
}

TEST(OpenNI2Source, IntrinsicsFromTheDepthFieldOfView) {
  RGBD_REQUIRE_DATA(kRecording);
  auto source = OpenNI2Source::open(file_options(test::data_path(kRecording)));
  ASSERT_TRUE(source) << source.error();
  const CameraIntrinsics& camera = (*source)->camera();
  EXPECT_EQ(camera.width, 640);
  EXPECT_EQ(camera.height, 480);
  // h 1.0145 rad, v 0.7898 rad -> fx = fy ~ 575.8 px.
  EXPECT_NEAR(camera.fx, 575.8, 0.5);
  EXPECT_NEAR(camera.fy, 575.8, 0.5);
  EXPECT_NEAR(camera.cx, 319.5, 1e-9);
  EXPECT_NEAR(camera.cy, 239.5, 1e-9);
  EXPECT_EQ(camera.depth_units_per_metre, 1000.0);
  EXPECT_NE((*source)->describe().find("depth stream FOV"), std::string::npos)
      << (*source)->describe();
}

TEST(OpenNI2Source, MirroredRecordingIsFlippedBack) {
  RGBD_REQUIRE_DATA(kRecording);
  auto source = OpenNI2Source::open(file_options(test::data_path(kRecording)));
  ASSERT_TRUE(source) << source.error();
  // Both streams were recorded mirrored and the file device cannot change it.
  EXPECT_TRUE((*source)->flips_color());
  EXPECT_TRUE((*source)->flips_depth());
}

TEST(OpenNI2Source, CameraOverrideAndPreset) {
  RGBD_REQUIRE_DATA(kRecording);
  OpenNI2Source::Options options = file_options(test::data_path(kRecording));
  options.camera = "freiburg1";
  auto preset = OpenNI2Source::open(options);
  ASSERT_TRUE(preset) << preset.error();
  EXPECT_NEAR((*preset)->camera().fx, 517.3, 1e-9);
  EXPECT_EQ((*preset)->camera().depth_units_per_metre, 1000.0);

  options.camera = "no_such_preset";
  auto unknown = OpenNI2Source::open(options);
  ASSERT_FALSE(unknown);
  EXPECT_NE(unknown.error().find("no_such_preset"), std::string::npos) << unknown.error();

  CameraIntrinsics given;
  given.fx = given.fy = 500.0;
  options.intrinsics = given;
  auto overridden = OpenNI2Source::open(options);
  ASSERT_TRUE(overridden) << overridden.error();
  EXPECT_EQ((*overridden)->camera().fx, 500.0);

  options.intrinsics->width = 320;
  options.intrinsics->height = 240;
  auto wrong_size = OpenNI2Source::open(options);
  ASSERT_FALSE(wrong_size);
  EXPECT_NE(wrong_size.error().find("640x480"), std::string::npos) << wrong_size.error();
}

TEST(OpenNI2Source, RealTimeSpeedTakesTheRecordingsDuration) {
  RGBD_REQUIRE_DATA(kRecording);
  OpenNI2Source::Options options = file_options(test::data_path(kRecording));
  options.speed = 1.0f;
  auto source = OpenNI2Source::open(options);
  ASSERT_TRUE(source) << source.error();
  const auto start = Clock::now();
  Drained out = drain(**source);
  const double elapsed = seconds_since(start);
  EXPECT_TRUE(out.ended);
  // Real-time playback may drop a frame the reader was slow to take, so only
  // most of them are required; the duration is the recording's 0.37 s.
  EXPECT_GE(out.frames.size(), 10u);
  EXPECT_GT(elapsed, 0.25);
  EXPECT_LT(elapsed, 5.0);
}

TEST(OpenNI2Source, RepeatLoopsWithRisingStamps) {
  RGBD_REQUIRE_DATA(kRecording);
  OpenNI2Source::Options options = file_options(test::data_path(kRecording));
  options.repeat = true;
  auto source = OpenNI2Source::open(options);
  ASSERT_TRUE(source) << source.error();
  EXPECT_FALSE((*source)->size_hint().has_value());
  Drained out = drain(**source, 30);
  EXPECT_FALSE(out.ended);
  ASSERT_EQ(out.frames.size(), 30u);
  for (size_t i = 1; i < out.frames.size(); ++i) {
    EXPECT_GT(out.frames[i].stamp_ns, out.frames[i - 1].stamp_ns) << "frame " << i;
    EXPECT_EQ(out.frames[i].sequence, i);
  }
  EXPECT_EQ(cv::countNonZero(out.frames[12].depth), 234942);  // the first frame again
}

TEST(OpenNI2Source, MissingFileFailsWithTheReason) {
  const auto start = Clock::now();
  auto source = OpenNI2Source::open(file_options("/nonexistent/folder/recording.oni"));
  ASSERT_FALSE(source);
  EXPECT_NE(source.error().find("/nonexistent/folder/recording.oni"), std::string::npos);
  EXPECT_NE(source.error().find("not found"), std::string::npos) << source.error();
  EXPECT_LT(seconds_since(start), 5.0);

  auto folder = OpenNI2Source::open(file_options(fs::temp_directory_path().string()));
  ASSERT_FALSE(folder);
  EXPECT_NE(folder.error().find("not a regular file"), std::string::npos) << folder.error();
}

TEST(OpenNI2Source, NoDeviceFailsQuicklyWithAClearMessage) {
  // OpenNI2 keeps a closed recording in its device list; "any device" must not
  // pick it up, so one is opened and closed first when the data is there.
  if (fs::exists(test::data_path(kRecording))) {
    auto recording = OpenNI2Source::open(file_options(test::data_path(kRecording)));
    ASSERT_TRUE(recording) << recording.error();
  }
  const auto start = Clock::now();
  auto source = OpenNI2Source::open(OpenNI2Source::Options{});
  if (source) {
    ASSERT_FALSE((*source)->is_file()) << (*source)->describe();
    GTEST_SKIP() << "an OpenNI2 device is attached: " << (*source)->describe();
  }
  EXPECT_NE(source.error().find(
                "no OpenNI2 device found (is the camera plugged in and its driver installed?)"),
            std::string::npos)
      << source.error();
  EXPECT_LT(seconds_since(start), 5.0);
}

TEST(OpenNI2Source, BadOptionsFail) {
  OpenNI2Source::Options options;
  options.read_timeout_ms = 0;
  EXPECT_FALSE(OpenNI2Source::open(options));
  options = OpenNI2Source::Options{};
  options.speed = 0.0f;
  EXPECT_FALSE(OpenNI2Source::open(options));
}

TEST(OpenNI2Source, TextFileFailsWithTheReason) {
  ScratchDir dir;
  const std::string path = dir.file("notes.oni");
  write_bytes(path, std::vector<char>{'n', 'o', 't', ' ', 'a', 'n', ' ', 'o', 'n', 'i', '\n'});
  auto source = OpenNI2Source::open(file_options(path));
  ASSERT_FALSE(source);
  EXPECT_NE(source.error().find(path), std::string::npos) << source.error();
  EXPECT_NE(source.error().find("cannot open"), std::string::npos) << source.error();
}

// A damaged copy either fails to open or gives frames and bad frames, then
// ends, within a bounded time; it never crashes or hangs.
void expect_bounded(const std::string& path) {
  const auto start = Clock::now();
  OpenNI2Source::Options options = file_options(path);
  options.read_timeout_ms = 500;
  auto source = OpenNI2Source::open(options);
  if (!source) {
    EXPECT_NE(source.error().find(path), std::string::npos) << source.error();
  } else {
    Drained out = drain(**source, 100);
    EXPECT_TRUE(out.ended);
    EXPECT_LE(out.frames.size() + out.bad.size(), 24u);
    for (const RgbdFrame& f : out.frames) {
      EXPECT_EQ(f.color.size(), cv::Size(640, 480));
      EXPECT_EQ(f.depth.size(), cv::Size(640, 480));
    }
    for (const std::string& reason : out.bad) EXPECT_FALSE(reason.empty());
  }
  EXPECT_LT(seconds_since(start), 10.0);
}

TEST(OpenNI2Source, TruncatedCopiesFailOrEnd) {
  RGBD_REQUIRE_DATA(kRecording);
  ScratchDir dir;
  const std::vector<char> bytes = read_bytes(test::data_path(kRecording));
  ASSERT_EQ(bytes.size(), 2'124'474u);
  for (size_t size : {size_t{100'000}, size_t{1'000'000}, size_t{2'000}, size_t{0}}) {
    SCOPED_TRACE("truncated to " + std::to_string(size) + " bytes");
    const std::string path = dir.file("truncated_" + std::to_string(size) + ".oni");
    write_bytes(path, std::vector<char>(bytes.begin(), bytes.begin() + size));
    expect_bounded(path);
  }
}

TEST(OpenNI2Source, GarbledCopyGivesBadFramesAndEnds) {
  RGBD_REQUIRE_DATA(kRecording);
  ScratchDir dir;
  std::vector<char> bytes = read_bytes(test::data_path(kRecording));
  // Overwrites 64 bytes every 50 kB through the frame data (not the header).
  uint32_t state = 7;
  for (size_t at = 300'000; at + 64 < 1'800'000; at += 50'000) {
    for (size_t j = 0; j < 64; ++j) {
      state = state * 1664525u + 1013904223u;
      bytes[at + j] = static_cast<char>(state >> 24);
    }
  }
  const std::string garbled = dir.file("garbled.oni");
  write_bytes(garbled, bytes);
  expect_bounded(garbled);

  // A zeroed stretch in the middle: frames stop arriving early.
  bytes = read_bytes(test::data_path(kRecording));
  std::fill(bytes.begin() + 600'000, bytes.begin() + 1'400'000, '\0');
  const std::string zeroed = dir.file("zeroed.oni");
  write_bytes(zeroed, bytes);
  expect_bounded(zeroed);
}

}  // namespace
}  // namespace rgbd::agent

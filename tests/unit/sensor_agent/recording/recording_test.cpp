// The agent's recording file: exact round trips, header and trailer, the
// .partial protocol, and what the reader does with damaged files.
#include "sensor_agent/recording/recording.hpp"

#include <unistd.h>

#include <array>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/codecs/encoded_frame.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "rgbd_proto/rgbd_recording.pb.h"
#include "tests/test_data.hpp"

namespace rgbd::agent {
namespace {

namespace fs = std::filesystem;
namespace pb = ::rgbd::recording;

using codec::EncodedFrame;

// --- the format as this test understands it, independently of the reader ----

constexpr char kMagic[] = "RGBDREC\n";
constexpr size_t kPreambleBytes = 12;
constexpr size_t kRecordHeaderBytes = 8;

uint32_t reference_crc32(const std::string& bytes) {
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char b : bytes) {
    crc ^= b;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

uint32_t get_u32(const std::string& bytes, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t{static_cast<uint8_t>(bytes[at + i])} << (8 * i);
  return v;
}

void put_u32(std::string& bytes, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) bytes[at + i] = static_cast<char>(static_cast<uint8_t>(v >> (8 * i)));
}

std::string u32_bytes(uint32_t v) {
  std::string s(4, '\0');
  put_u32(s, 0, v);
  return s;
}

std::string framed(const std::string& payload) {
  return u32_bytes(static_cast<uint32_t>(payload.size())) + u32_bytes(reference_crc32(payload)) +
         payload;
}

struct RecordSpan {
  size_t offset = 0;  // of the record header
  size_t length = 0;  // of the payload
  size_t payload() const { return offset + kRecordHeaderBytes; }
  size_t end() const { return payload() + length; }
};

// Walks the records of an undamaged file: [0] header, then frames, then trailer.
std::vector<RecordSpan> record_spans(const std::string& bytes) {
  std::vector<RecordSpan> spans;
  size_t at = kPreambleBytes;
  while (at + kRecordHeaderBytes <= bytes.size()) {
    RecordSpan span{at, get_u32(bytes, at)};
    if (span.end() > bytes.size()) break;
    spans.push_back(span);
    at = span.end();
  }
  return spans;
}

// --- files ---------------------------------------------------------------------

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

// A folder of its own per test: CTest runs the tests of this file in parallel.
class RecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("recording_test_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
};

// --- frames --------------------------------------------------------------------

CameraIntrinsics odd_camera() {
  CameraIntrinsics c;
  c.width = 320;
  c.height = 240;
  c.fx = 262.123456789012345;
  c.fy = 263.000000000000001;
  c.cx = 159.25;
  c.cy = -0.0;
  c.distortion = {0.262383, -0.953104, -0.005358, 0.002628, 1.163314};
  c.depth_units_per_metre = 1000.0;
  return c;
}

// Frames with every field set to something a lossy or lazy round trip would
// change: random bytes, extreme integers, a non-UTF-8 camera id.
std::vector<EncodedFrame> synthetic_frames(int count, size_t payload_bytes, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  const codec::DepthCodec depth_codecs[] = {codec::DepthCodec::kPng16, codec::DepthCodec::kZstd,
                                            codec::DepthCodec::kRvl};
  std::vector<EncodedFrame> frames;
  for (int i = 0; i < count; ++i) {
    EncodedFrame f;
    f.sequence = (i == count - 1) ? std::numeric_limits<uint64_t>::max() : uint64_t(i) * 1000;
    f.stamp_ns = (i == 0) ? std::numeric_limits<int64_t>::min() : 1'305'031'102'175'304'000 + i;
    f.depth_stamp_ns = (i == 0) ? -1 : f.stamp_ns - 12'345;
    f.camera_id = (i % 2 == 0) ? std::string("xtion\xff\xfe", 7) : std::string();
    f.camera = odd_camera();
    f.camera.width += i;
    f.color_codec = codec::ColorCodec::kJpeg;
    f.color.resize(payload_bytes + static_cast<size_t>(i));
    for (auto& b : f.color) b = static_cast<uint8_t>(byte(rng));
    f.depth_codec = depth_codecs[i % 3];
    f.depth.resize((i == 1) ? 0 : payload_bytes / 2);
    for (auto& b : f.depth) b = static_cast<uint8_t>(byte(rng));
    f.sharpness =
        (i == 2) ? std::numeric_limits<float>::denorm_min() : 0.1f * static_cast<float>(i);
    frames.push_back(std::move(f));
  }
  return frames;
}

void expect_same_camera(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  // Bitwise: -0.0 == 0.0 would hide a lossy conversion.
  EXPECT_EQ(std::memcmp(&a.fx, &b.fx, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.fy, &b.fy, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.cx, &b.cx, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.cy, &b.cy, sizeof(double)), 0);
  EXPECT_EQ(a.distortion, b.distortion);
  EXPECT_EQ(a.depth_units_per_metre, b.depth_units_per_metre);
}

void expect_same_frame(const EncodedFrame& a, const EncodedFrame& b) {
  SCOPED_TRACE("frame " + std::to_string(a.sequence));
  EXPECT_EQ(a.sequence, b.sequence);
  EXPECT_EQ(a.stamp_ns, b.stamp_ns);
  EXPECT_EQ(a.depth_stamp_ns, b.depth_stamp_ns);
  EXPECT_EQ(a.camera_id, b.camera_id);
  expect_same_camera(a.camera, b.camera);
  EXPECT_EQ(a.color_codec, b.color_codec);
  EXPECT_TRUE(a.color == b.color) << "colour bytes differ";
  EXPECT_EQ(a.depth_codec, b.depth_codec);
  EXPECT_TRUE(a.depth == b.depth) << "depth bytes differ";
  EXPECT_EQ(std::memcmp(&a.sharpness, &b.sharpness, sizeof(float)), 0);
}

RecordingInfo test_info() {
  RecordingInfo info;
  info.camera_id = "xtion0";
  info.source = "synthetic:recording_test";
  info.created_unix_ns = 1'700'000'000'123'456'789;
  info.camera = odd_camera();
  return info;
}

void write_recording(const std::string& file, const std::vector<EncodedFrame>& frames,
                     const RecordingInfo& info = test_info()) {
  auto writer = RecordingWriter::create(file, info);
  ASSERT_TRUE(writer.ok()) << writer.error();
  for (const EncodedFrame& f : frames) {
    Status s = (*writer)->append(f);
    ASSERT_TRUE(s.ok()) << s.error();
  }
  Status s = (*writer)->close();
  ASSERT_TRUE(s.ok()) << s.error();
}

struct ReadOutcome {
  std::vector<EncodedFrame> frames;
  std::vector<std::string> failures;
  bool ended = false;  // next() said end of stream within the call budget
};

// Reads to the end, but never more than max_calls times, so that a reader
// that fails to advance shows up as a test failure instead of a hang.
ReadOutcome read_all(RecordingReader& reader, int max_calls = 10'000) {
  ReadOutcome out;
  for (int i = 0; i < max_calls; ++i) {
    auto item = reader.next();
    if (!item.ok()) {
      out.failures.push_back(item.error());
      continue;
    }
    if (!item->has_value()) {
      out.ended = true;
      break;
    }
    out.frames.push_back(std::move(**item));
  }
  return out;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// --- tests ---------------------------------------------------------------------

TEST(RecordingFormat, ReferenceCrcIsStandardCrc32) {
  EXPECT_EQ(reference_crc32("123456789"), 0xCBF43926u);
}

TEST_F(RecordingTest, Fr1FramesRoundTripExactly) {
  RGBD_REQUIRE_DATA("rgbd_dataset_freiburg1_xyz/rgb.txt");
  auto source = TumFolderSource::open(test::data_path("rgbd_dataset_freiburg1_xyz"));
  ASSERT_TRUE(source.ok()) << source.error();
  const CameraIntrinsics camera = (*source)->camera();
  const codec::DepthCodec depth_codecs[] = {codec::DepthCodec::kPng16, codec::DepthCodec::kZstd,
                                            codec::DepthCodec::kRvl};
  std::vector<EncodedFrame> frames;
  std::vector<cv::Mat> depths;
  for (int i = 0; frames.size() < 6 && i < 20; ++i) {
    SourceItem item = (*source)->next();
    if (item.kind == SourceItem::Kind::kEnd) break;
    if (item.kind != SourceItem::Kind::kFrame) continue;
    codec::FrameEncoding encoding;
    encoding.depth_codec = depth_codecs[frames.size() % 3];
    auto encoded = codec::encode_frame(item.frame, camera, encoding, "xtion0");
    ASSERT_TRUE(encoded.ok()) << encoded.error();
    encoded->sharpness = 12.5f + static_cast<float>(frames.size());
    frames.push_back(std::move(*encoded));
    depths.push_back(item.frame.depth);
  }
  ASSERT_EQ(frames.size(), 6u);

  RecordingInfo info = test_info();
  info.camera = camera;
  info.source = "tum:" + test::data_path("rgbd_dataset_freiburg1_xyz");
  const std::string file = path("fr1.rgbdrec");
  write_recording(file, frames, info);

  auto reader = RecordingReader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_EQ((*reader)->info().frame_count, 6u);
  EXPECT_TRUE((*reader)->info().complete);
  EXPECT_EQ((*reader)->info().source, info.source);
  ASSERT_TRUE((*reader)->info().camera.has_value());
  expect_same_camera(*(*reader)->info().camera, camera);
  ReadOutcome read = read_all(**reader);
  EXPECT_TRUE(read.ended);
  EXPECT_TRUE(read.failures.empty()) << read.failures.front();
  ASSERT_EQ(read.frames.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    expect_same_frame(read.frames[i], frames[i]);
    auto decoded = codec::decode_frame(read.frames[i]);
    ASSERT_TRUE(decoded.ok()) << decoded.error();
    EXPECT_EQ(cv::norm(decoded->depth, depths[i], cv::NORM_INF), 0.0);
  }
}

TEST_F(RecordingTest, SyntheticFramesRoundTripExactly) {
  const auto frames = synthetic_frames(7, 3000, 1);
  const std::string file = path("synthetic.rgbdrec");
  write_recording(file, frames);
  auto reader = RecordingReader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error();
  ReadOutcome read = read_all(**reader);
  EXPECT_TRUE(read.ended);
  EXPECT_TRUE(read.failures.empty()) << read.failures.front();
  ASSERT_EQ(read.frames.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i) expect_same_frame(read.frames[i], frames[i]);
  // The end is sticky.
  auto again = (*reader)->next();
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(again->has_value());
}

TEST_F(RecordingTest, EmptyRecordingHasHeaderAndTrailer) {
  const std::string file = path("empty.rgbdrec");
  write_recording(file, {});
  auto reader = RecordingReader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_TRUE((*reader)->info().complete);
  EXPECT_EQ((*reader)->info().frame_count, 0u);
  ReadOutcome read = read_all(**reader);
  EXPECT_TRUE(read.ended);
  EXPECT_TRUE(read.frames.empty());
  EXPECT_TRUE(read.failures.empty());
}

TEST_F(RecordingTest, HeaderAndTrailerDescribeTheRecording) {
  const auto frames = synthetic_frames(4, 500, 2);
  const std::string file = path("info.rgbdrec");
  write_recording(file, frames);
  auto reader = RecordingReader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error();
  const RecordingInfo& info = (*reader)->info();
  EXPECT_EQ(info.camera_id, "xtion0");
  EXPECT_EQ(info.source, "synthetic:recording_test");
  EXPECT_EQ(info.created_unix_ns, 1'700'000'000'123'456'789);
  EXPECT_EQ(info.frame_count, 4u);
  EXPECT_TRUE(info.complete);
  ASSERT_TRUE(info.camera.has_value());
  expect_same_camera(*info.camera, odd_camera());

  // The trailer's count comes from the writer, not from counting: check the
  // trailer record itself.
  const std::string bytes = read_bytes(file);
  const auto spans = record_spans(bytes);
  ASSERT_EQ(spans.size(), 6u);
  EXPECT_EQ(spans.back().end(), bytes.size());
  pb::Record trailer;
  ASSERT_TRUE(trailer.ParseFromString(bytes.substr(spans.back().payload(), spans.back().length)));
  ASSERT_TRUE(trailer.has_trailer());
  EXPECT_EQ(trailer.trailer().frame_count(), 4u);
}

TEST_F(RecordingTest, CreationTimeDefaultsToNowAndCameraIsOptional) {
  RecordingInfo info;
  info.camera_id = "cam";
  const auto now_ns = [] {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::system_clock::now().time_since_epoch())
        .count();
  };
  const int64_t before = now_ns();
  const std::string file = path("now.rgbdrec");
  write_recording(file, synthetic_frames(1, 10, 3), info);
  const int64_t after = now_ns();
  auto reader = RecordingReader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_GE((*reader)->info().created_unix_ns, before);
  EXPECT_LE((*reader)->info().created_unix_ns, after);
  EXPECT_FALSE((*reader)->info().camera.has_value());
  EXPECT_EQ((*reader)->info().source, "");
}

TEST_F(RecordingTest, PartialFileUntilClose) {
  const std::string file = path("rec.rgbdrec");
  const std::string partial = file + ".partial";
  auto writer = RecordingWriter::create(file, test_info());
  ASSERT_TRUE(writer.ok()) << writer.error();
  EXPECT_FALSE(fs::exists(file));
  EXPECT_TRUE(fs::exists(partial));
  const auto frames = synthetic_frames(3, 2000, 4);
  for (const auto& f : frames) ASSERT_TRUE((*writer)->append(f).ok());
  EXPECT_EQ((*writer)->frames_written(), 3u);
  EXPECT_FALSE(fs::exists(file));
  EXPECT_EQ(fs::file_size(partial), (*writer)->bytes_written());

  // A crash now leaves a trailerless .partial, which reads fine.
  const std::string crashed = path("crashed.rgbdrec");
  fs::copy_file(partial, crashed);
  {
    auto reader = RecordingReader::open(crashed);
    ASSERT_TRUE(reader.ok()) << reader.error();
    EXPECT_FALSE((*reader)->info().complete);
    EXPECT_EQ((*reader)->info().frame_count, 0u);
    EXPECT_EQ((*reader)->info().camera_id, "xtion0");
    ReadOutcome read = read_all(**reader);
    EXPECT_TRUE(read.ended);
    EXPECT_TRUE(read.failures.empty()) << read.failures.front();
    ASSERT_EQ(read.frames.size(), 3u);
    for (size_t i = 0; i < 3; ++i) expect_same_frame(read.frames[i], frames[i]);
  }

  ASSERT_TRUE((*writer)->close().ok());
  EXPECT_TRUE(fs::exists(file));
  EXPECT_FALSE(fs::exists(partial));
  EXPECT_EQ(fs::file_size(file), (*writer)->bytes_written());
  EXPECT_TRUE((*writer)->close().ok()) << "a second close is a no-op";
  Status late = (*writer)->append(frames[0]);
  ASSERT_FALSE(late.ok());
  EXPECT_TRUE(contains(late.error(), "closed")) << late.error();
}

TEST_F(RecordingTest, DestructorClosesAndRenames) {
  const std::string file = path("dtor.rgbdrec");
  {
    auto writer = RecordingWriter::create(file, test_info());
    ASSERT_TRUE(writer.ok()) << writer.error();
    ASSERT_TRUE((*writer)->append(synthetic_frames(1, 100, 5)[0]).ok());
  }
  EXPECT_FALSE(fs::exists(file + ".partial"));
  auto reader = RecordingReader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_TRUE((*reader)->info().complete);
  EXPECT_EQ((*reader)->info().frame_count, 1u);
}

TEST_F(RecordingTest, WriterFailsClearlyAndRefusesOversizedFrames) {
  const std::string nowhere = path("missing/dir/rec.rgbdrec");
  auto bad = RecordingWriter::create(nowhere, test_info());
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(contains(bad.error(), nowhere + ".partial")) << bad.error();
  EXPECT_TRUE(contains(bad.error(), "No such file")) << bad.error();
  EXPECT_FALSE(RecordingWriter::create("", test_info()).ok());

  // A record the reader would reject is not written, and the writer goes on.
  const std::string file = path("big.rgbdrec");
  auto writer = RecordingWriter::create(file, test_info());
  ASSERT_TRUE(writer.ok()) << writer.error();
  const auto frames = synthetic_frames(2, 100, 6);
  ASSERT_TRUE((*writer)->append(frames[0]).ok());
  EncodedFrame huge = frames[0];
  huge.color.assign(size_t{65} << 20, 0x55);
  Status s = (*writer)->append(huge);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(contains(s.error(), "limit")) << s.error();
  huge = EncodedFrame();
  ASSERT_TRUE((*writer)->append(frames[1]).ok());
  ASSERT_TRUE((*writer)->close().ok());
  auto reader = RecordingReader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_EQ((*reader)->info().frame_count, 2u);
  ReadOutcome read = read_all(**reader);
  EXPECT_TRUE(read.failures.empty());
  ASSERT_EQ(read.frames.size(), 2u);
  expect_same_frame(read.frames[1], frames[1]);
}

TEST_F(RecordingTest, MissingFileAndDirectoryFailClearly) {
  const std::string missing = path("nope.rgbdrec");
  auto reader = RecordingReader::open(missing);
  ASSERT_FALSE(reader.ok());
  EXPECT_TRUE(contains(reader.error(), missing)) << reader.error();
  EXPECT_TRUE(contains(reader.error(), "No such file")) << reader.error();

  auto dir = RecordingReader::open(dir_.string());
  ASSERT_FALSE(dir.ok());
  EXPECT_TRUE(contains(dir.error(), "not a regular file")) << dir.error();
}

TEST_F(RecordingTest, WrongMagicOrVersionFailsClearly) {
  const std::string text = path("text.rgbdrec");
  write_bytes(text, "# timestamp filename\n1305031102.175304 rgb/1305031102.175304.png\n");
  auto a = RecordingReader::open(text);
  ASSERT_FALSE(a.ok());
  EXPECT_TRUE(contains(a.error(), "not an RGB-D recording")) << a.error();
  EXPECT_TRUE(contains(a.error(), "magic")) << a.error();

  const std::string tiny = path("tiny.rgbdrec");
  write_bytes(tiny, "RGB");
  auto b = RecordingReader::open(tiny);
  ASSERT_FALSE(b.ok());
  EXPECT_TRUE(contains(b.error(), "not an RGB-D recording")) << b.error();

  const std::string empty = path("empty.rgbdrec");
  write_bytes(empty, "");
  EXPECT_FALSE(RecordingReader::open(empty).ok());

  const std::string good = path("good.rgbdrec");
  write_recording(good, synthetic_frames(2, 100, 7));
  std::string bytes = read_bytes(good);
  ASSERT_EQ(bytes.compare(0, 8, kMagic), 0) << "magic as documented in the .proto";
  ASSERT_EQ(get_u32(bytes, 8), 1u);
  put_u32(bytes, 8, 2);
  const std::string future = path("future.rgbdrec");
  write_bytes(future, bytes);
  auto c = RecordingReader::open(future);
  ASSERT_FALSE(c.ok());
  EXPECT_TRUE(contains(c.error(), "version 2")) << c.error();

  const std::string headless = path("headless.rgbdrec");
  write_bytes(headless, read_bytes(good).substr(0, kPreambleBytes));
  auto d = RecordingReader::open(headless);
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(contains(d.error(), "no header")) << d.error();
}

TEST_F(RecordingTest, BitFlipInOneFrameFailsOnlyThatFrame) {
  const auto frames = synthetic_frames(5, 4000, 8);
  const std::string good = path("good.rgbdrec");
  write_recording(good, frames);
  const std::string original = read_bytes(good);
  const auto spans = record_spans(original);
  ASSERT_EQ(spans.size(), frames.size() + 2);

  std::string bytes = original;
  const RecordSpan& third = spans[3];  // header is [0]
  bytes[third.payload() + third.length / 2] ^= 0x10;
  const std::string damaged = path("damaged.rgbdrec");
  write_bytes(damaged, bytes);
  auto reader = RecordingReader::open(damaged);
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_EQ((*reader)->info().frame_count, 5u);
  ReadOutcome read = read_all(**reader);
  EXPECT_TRUE(read.ended);
  ASSERT_EQ(read.failures.size(), 1u);
  EXPECT_TRUE(contains(read.failures[0], "checksum")) << read.failures[0];
  EXPECT_TRUE(contains(read.failures[0], std::to_string(third.offset))) << read.failures[0];
  ASSERT_EQ(read.frames.size(), 4u);
  expect_same_frame(read.frames[0], frames[0]);
  expect_same_frame(read.frames[1], frames[1]);
  expect_same_frame(read.frames[2], frames[3]);
  expect_same_frame(read.frames[3], frames[4]);
}

TEST_F(RecordingTest, EveryBitFlipInAFramePayloadOrChecksumCostsExactlyThatFrame) {
  const auto frames = synthetic_frames(3, 40, 9);
  const std::string good = path("good.rgbdrec");
  write_recording(good, frames);
  const std::string original = read_bytes(good);
  const auto spans = record_spans(original);
  ASSERT_EQ(spans.size(), 5u);
  const RecordSpan& second = spans[2];
  const std::string damaged = path("damaged.rgbdrec");
  for (size_t at = second.offset + 4; at < second.end(); ++at) {
    SCOPED_TRACE("flipped byte " + std::to_string(at));
    std::string bytes = original;
    bytes[at] ^= static_cast<char>(1 << (at % 8));
    write_bytes(damaged, bytes);
    auto reader = RecordingReader::open(damaged);
    ASSERT_TRUE(reader.ok()) << reader.error();
    ReadOutcome read = read_all(**reader);
    EXPECT_TRUE(read.ended);
    ASSERT_EQ(read.failures.size(), 1u);
    ASSERT_EQ(read.frames.size(), 2u);
    expect_same_frame(read.frames[0], frames[0]);
    expect_same_frame(read.frames[1], frames[2]);
  }
}

TEST_F(RecordingTest, ImplausibleLengthEndsTheStreamWithOneFailure) {
  const auto frames = synthetic_frames(4, 300, 10);
  const std::string good = path("good.rgbdrec");
  write_recording(good, frames);
  std::string bytes = read_bytes(good);
  const auto spans = record_spans(bytes);
  put_u32(bytes, spans[2].offset, 0xFFFFFFF0u);
  const std::string damaged = path("damaged.rgbdrec");
  write_bytes(damaged, bytes);
  auto reader = RecordingReader::open(damaged);
  ASSERT_TRUE(reader.ok()) << reader.error();
  // Nothing after a bad length can be found, the trailer included.
  EXPECT_FALSE((*reader)->info().complete);
  ReadOutcome read = read_all(**reader);
  EXPECT_TRUE(read.ended);
  ASSERT_EQ(read.failures.size(), 1u);
  EXPECT_TRUE(contains(read.failures[0], "length")) << read.failures[0];
  ASSERT_EQ(read.frames.size(), 1u);
  expect_same_frame(read.frames[0], frames[0]);
}

TEST_F(RecordingTest, TruncationAtEveryOffsetFailsAtMostOnce) {
  const auto frames = synthetic_frames(4, 60, 11);
  const std::string good = path("good.rgbdrec");
  write_recording(good, frames);
  const std::string original = read_bytes(good);
  const auto spans = record_spans(original);
  ASSERT_EQ(spans.size(), 6u);
  const std::string cut = path("cut.rgbdrec");
  for (size_t size = 0; size < original.size(); ++size) {
    SCOPED_TRACE("truncated to " + std::to_string(size) + " of " + std::to_string(original.size()) +
                 " bytes");
    write_bytes(cut, original.substr(0, size));
    auto reader = RecordingReader::open(cut);
    if (size < spans[0].end()) {
      ASSERT_FALSE(reader.ok());
      EXPECT_FALSE(reader.error().empty());
      continue;
    }
    ASSERT_TRUE(reader.ok()) << reader.error();
    EXPECT_FALSE((*reader)->info().complete);
    size_t complete_frames = 0;
    bool at_boundary = false;
    for (size_t i = 1; i < spans.size(); ++i) {
      if (spans[i].end() <= size && i + 1 < spans.size()) ++complete_frames;
      if (spans[i - 1].end() == size) at_boundary = true;
    }
    ReadOutcome read = read_all(**reader, 100);
    EXPECT_TRUE(read.ended);
    EXPECT_EQ(read.failures.size(), at_boundary ? 0u : 1u);
    ASSERT_EQ(read.frames.size(), complete_frames);
    for (size_t i = 0; i < complete_frames; ++i) expect_same_frame(read.frames[i], frames[i]);
  }
}

TEST_F(RecordingTest, TruncatedLargeRecordingAtRandomOffsets) {
  const auto frames = synthetic_frames(5, 50'000, 12);
  const std::string good = path("good.rgbdrec");
  write_recording(good, frames);
  const std::string original = read_bytes(good);
  std::mt19937 rng(12);
  std::uniform_int_distribution<size_t> offset(0, original.size() - 1);
  const std::string cut = path("cut.rgbdrec");
  for (int trial = 0; trial < 60; ++trial) {
    const size_t size = offset(rng);
    SCOPED_TRACE("truncated to " + std::to_string(size));
    write_bytes(cut, original.substr(0, size));
    auto reader = RecordingReader::open(cut);
    if (!reader.ok()) continue;
    ReadOutcome read = read_all(**reader, 100);
    EXPECT_TRUE(read.ended);
    EXPECT_LE(read.failures.size(), 1u);
    for (size_t i = 0; i < read.frames.size(); ++i) expect_same_frame(read.frames[i], frames[i]);
  }
}

TEST_F(RecordingTest, RandomDamageNeverHangs) {
  const auto frames = synthetic_frames(6, 200, 13);
  const std::string good = path("good.rgbdrec");
  write_recording(good, frames);
  const std::string original = read_bytes(good);
  std::mt19937 rng(13);
  std::uniform_int_distribution<size_t> where(0, original.size() - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  const std::string damaged = path("damaged.rgbdrec");
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes = original;
    for (int k = 0; k < 1 + trial % 8; ++k) bytes[where(rng)] = static_cast<char>(byte(rng));
    write_bytes(damaged, bytes);
    auto reader = RecordingReader::open(damaged);
    if (!reader.ok()) continue;
    // Every call moves past at least one record header, or ends.
    ReadOutcome read = read_all(**reader, static_cast<int>(original.size() / 8 + 2));
    EXPECT_TRUE(read.ended) << "trial " << trial;
  }
}

TEST_F(RecordingTest, RewindRestartsAtTheFirstFrame) {
  const auto frames = synthetic_frames(5, 700, 14);
  const std::string file = path("loop.rgbdrec");
  write_recording(file, frames);
  auto reader = RecordingReader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error();
  for (int i = 0; i < 2; ++i) ASSERT_TRUE((*reader)->next().ok());
  ASSERT_TRUE((*reader)->rewind().ok());
  for (int loop = 0; loop < 3; ++loop) {
    SCOPED_TRACE("loop " + std::to_string(loop));
    ReadOutcome read = read_all(**reader);
    EXPECT_TRUE(read.ended);
    EXPECT_TRUE(read.failures.empty());
    ASSERT_EQ(read.frames.size(), frames.size());
    for (size_t i = 0; i < frames.size(); ++i) expect_same_frame(read.frames[i], frames[i]);
    ASSERT_TRUE((*reader)->rewind().ok());
  }

  // A damaged tail fails again on every loop, and never blocks the rewind.
  const std::string original = read_bytes(file);
  const std::string cut = path("cut.rgbdrec");
  write_bytes(cut, original.substr(0, original.size() - 20));
  auto damaged = RecordingReader::open(cut);
  ASSERT_TRUE(damaged.ok()) << damaged.error();
  for (int loop = 0; loop < 2; ++loop) {
    ReadOutcome read = read_all(**damaged);
    EXPECT_TRUE(read.ended);
    EXPECT_EQ(read.failures.size(), 1u);
    EXPECT_EQ(read.frames.size(), frames.size());
    ASSERT_TRUE((*damaged)->rewind().ok());
  }
}

// A file written by hand from the format description: checks that the reader
// follows the documented layout, and rejects bad content behind a good CRC.
TEST_F(RecordingTest, ReadsHandWrittenFileAndRejectsBadContent) {
  const auto serialized = [](const pb::Record& r) {
    std::string s;
    EXPECT_TRUE(r.SerializeToString(&s));
    return s;
  };
  const auto good_frame = [](uint64_t sequence) {
    pb::Record r;
    pb::Frame* f = r.mutable_frame();
    f->set_sequence(sequence);
    f->set_stamp_ns(42);
    f->set_camera_id("hand");
    pb::CameraIntrinsics* c = f->mutable_camera();
    c->set_width(4);
    c->set_height(3);
    for (int i = 0; i < 5; ++i) c->add_distortion(0.0);
    f->set_color_codec(pb::COLOR_CODEC_JPEG);
    f->set_color("jpeg bytes");
    f->set_depth_codec(pb::DEPTH_CODEC_RVL);
    f->set_depth("rvl bytes");
    return r;
  };

  std::string bytes(kMagic, 8);
  bytes += u32_bytes(1);
  pb::Record header;
  header.mutable_header()->set_format_version(1);
  header.mutable_header()->set_camera_id("hand");
  bytes += framed(serialized(header));
  bytes += framed(serialized(good_frame(1)));
  pb::Record unknown_depth = good_frame(2);
  unknown_depth.mutable_frame()->set_depth_codec(static_cast<pb::DepthCodec>(9));
  bytes += framed(serialized(unknown_depth));
  pb::Record unset_color = good_frame(3);
  unset_color.mutable_frame()->set_color_codec(pb::COLOR_CODEC_UNSPECIFIED);
  bytes += framed(serialized(unset_color));
  pb::Record short_distortion = good_frame(4);
  short_distortion.mutable_frame()->mutable_camera()->mutable_distortion()->RemoveLast();
  bytes += framed(serialized(short_distortion));
  pb::Record no_camera = good_frame(5);
  no_camera.mutable_frame()->clear_camera();
  bytes += framed(serialized(no_camera));
  bytes += framed("");                                  // empty Record
  bytes += framed(std::string("\xff\xff\xff\xff", 4));  // not protobuf
  bytes += framed(serialized(header));                  // a second header
  bytes += framed(serialized(good_frame(6)));
  pb::Record trailer;
  trailer.mutable_trailer()->set_frame_count(2);
  bytes += framed(serialized(trailer));

  const std::string file = path("hand.rgbdrec");
  write_bytes(file, bytes);
  auto reader = RecordingReader::open(file);
  ASSERT_TRUE(reader.ok()) << reader.error();
  EXPECT_EQ((*reader)->info().camera_id, "hand");
  EXPECT_TRUE((*reader)->info().complete);
  EXPECT_EQ((*reader)->info().frame_count, 2u);
  ReadOutcome read = read_all(**reader);
  EXPECT_TRUE(read.ended);
  ASSERT_EQ(read.frames.size(), 2u);
  EXPECT_EQ(read.frames[0].sequence, 1u);
  EXPECT_EQ(read.frames[0].depth_codec, codec::DepthCodec::kRvl);
  EXPECT_EQ(std::string(read.frames[0].depth.begin(), read.frames[0].depth.end()), "rvl bytes");
  EXPECT_EQ(read.frames[1].sequence, 6u);
  ASSERT_EQ(read.failures.size(), 7u);
  EXPECT_TRUE(contains(read.failures[0], "unknown depth codec value 9")) << read.failures[0];
  EXPECT_TRUE(contains(read.failures[1], "unknown colour codec value 0")) << read.failures[1];
  EXPECT_TRUE(contains(read.failures[2], "distortion")) << read.failures[2];
  EXPECT_TRUE(contains(read.failures[3], "no camera")) << read.failures[3];
  EXPECT_TRUE(contains(read.failures[4], "empty")) << read.failures[4];
  EXPECT_TRUE(contains(read.failures[5], "unparsable")) << read.failures[5];
  EXPECT_TRUE(contains(read.failures[6], "header")) << read.failures[6];

  // The first record must be the header.
  std::string headerless(kMagic, 8);
  headerless += u32_bytes(1) + framed(serialized(good_frame(1)));
  write_bytes(file, headerless);
  auto bad = RecordingReader::open(file);
  ASSERT_FALSE(bad.ok());
  EXPECT_TRUE(contains(bad.error(), "not a header")) << bad.error();
}

}  // namespace
}  // namespace rgbd::agent

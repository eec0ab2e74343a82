// fuzz_seed_writer OUT_DIR [DATA_DIR]: writes valid seed inputs for the fuzz
// targets into OUT_DIR/<target>/, from the project's own encoders: a tiny
// frame (the first fr1 frame from DATA_DIR/rgbd_dataset_freiburg1_xyz
// shrunk to 40x30, or a synthetic one without the data) compressed with
// every codec, frame and map messages as CDR, and a recording file. Every
// seed is well under 64 KB. tests/fuzz/make_seeds.sh runs it and adds the
// config and TUM seeds.

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/codecs/codec.hpp"
#include "common/codecs/encoded_frame.hpp"
#include "common/dds/frame_messages.hpp"
#include "common/dds/map_messages.hpp"
#include "common/map_update.hpp"
#include "common/voxel_key.hpp"
#include "map_server/core/map_files.hpp"
#include "map_server/core/tree_queries.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"
#include "sensor_agent/recording/recording.hpp"
#include "tests/fuzz/fuzz_cdr.hpp"

namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<uint8_t>;

constexpr int kWidth = 40;
constexpr int kHeight = 30;

fs::path g_out;

void write_seed(const std::string& target, const std::string& name, const Bytes& bytes) {
  const fs::path dir = g_out / target;
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    std::fprintf(stderr, "cannot write %s/%s\n", dir.c_str(), name.c_str());
    std::exit(1);
  }
  if (bytes.size() >= 64 * 1024) {
    std::fprintf(stderr, "seed %s/%s is %zu bytes (limit 64 KB)\n", dir.c_str(), name.c_str(),
                 bytes.size());
    std::exit(1);
  }
}

template <typename T>
T must(rgbd::Result<T> r, const char* what) {
  if (!r) {
    std::fprintf(stderr, "%s: %s\n", what, r.error().c_str());
    std::exit(1);
  }
  return std::move(*r);
}

struct TinyFrame {
  rgbd::RgbdFrame frame;
  rgbd::CameraIntrinsics camera;
};

// The first fr1 frame shrunk to 40x30 (nearest for depth: no invented
// values), or a synthetic scene with holes when the data is not there.
TinyFrame tiny_frame(const std::string& data_dir) {
  TinyFrame t;
  t.camera.width = kWidth;
  t.camera.height = kHeight;
  const double scale = static_cast<double>(kWidth) / 640.0;
  t.camera.fx = 517.3 * scale;
  t.camera.fy = 516.5 * scale;
  t.camera.cx = 318.6 * scale;
  t.camera.cy = 255.3 * scale;
  t.camera.distortion = {0.2624, -0.9531, -0.0054, 0.0026, 1.1633};
  t.frame.sequence = 7;
  t.frame.stamp_ns = 1305031102175304000;
  t.frame.depth_stamp_ns = 1305031102160407000;
  const fs::path fr1 = fs::path(data_dir) / "rgbd_dataset_freiburg1_xyz";
  const cv::Mat color = cv::imread((fr1 / "rgb/1305031102.175304.png").string(), cv::IMREAD_COLOR);
  const cv::Mat depth =
      cv::imread((fr1 / "depth/1305031102.160407.png").string(), cv::IMREAD_UNCHANGED);
  if (!color.empty() && depth.type() == CV_16UC1) {
    cv::resize(color, t.frame.color, cv::Size(kWidth, kHeight), 0, 0, cv::INTER_AREA);
    cv::resize(depth, t.frame.depth, cv::Size(kWidth, kHeight), 0, 0, cv::INTER_NEAREST);
    std::printf("seeds from the first fr1 frame\n");
  } else {
    t.frame.color.create(kHeight, kWidth, CV_8UC3);
    t.frame.depth.create(kHeight, kWidth, CV_16UC1);
    for (int r = 0; r < kHeight; ++r)
      for (int c = 0; c < kWidth; ++c) {
        t.frame.color.at<cv::Vec3b>(r, c) =
            cv::Vec3b(static_cast<uint8_t>(6 * c), static_cast<uint8_t>(8 * r), 128);
        t.frame.depth.at<uint16_t>(r, c) =
            (r * 7 + c * 3) % 11 == 0 ? 0 : static_cast<uint16_t>(5000 + 30 * r + 11 * c);
      }
    std::printf("no fr1 data: synthetic seeds\n");
  }
  return t;
}

Bytes with_prefix(std::initializer_list<uint8_t> prefix, const Bytes& stream) {
  Bytes out(prefix);
  out.insert(out.end(), stream.begin(), stream.end());
  return out;
}

void depth_seeds(const TinyFrame& t) {
  // A smooth ramp with one hole, and an image that is all holes.
  cv::Mat ramp(6, 9, CV_16UC1);
  for (int r = 0; r < ramp.rows; ++r)
    for (int c = 0; c < ramp.cols; ++c)
      ramp.at<uint16_t>(r, c) = static_cast<uint16_t>(700 + r * c);
  ramp.at<uint16_t>(2, 3) = 0;
  const cv::Mat holes = cv::Mat::zeros(4, 5, CV_16UC1);
  const cv::Mat one(1, 1, CV_16UC1, cv::Scalar(65535));
  for (rgbd::codec::DepthCodec codec :
       {rgbd::codec::DepthCodec::kPng16, rgbd::codec::DepthCodec::kZstd,
        rgbd::codec::DepthCodec::kRvl}) {
    const std::string target = std::string("fuzz_depth_") + rgbd::codec::to_string(codec);
    int n = 0;
    for (const cv::Mat& depth : {t.frame.depth, ramp, holes, one}) {
      const Bytes stream = must(rgbd::codec::encode_depth(depth, codec), "encode depth");
      write_seed(target, "seed_" + std::to_string(n++),
                 with_prefix({static_cast<uint8_t>(depth.cols - 1),
                              static_cast<uint8_t>(depth.rows - 1), 1},
                             stream));
    }
  }
}

void jpeg_seeds(const TinyFrame& t) {
  const cv::Mat& bgr = t.frame.color;
  const auto prefixed = [&](const Bytes& stream) {
    return with_prefix({static_cast<uint8_t>(bgr.cols - 1), static_cast<uint8_t>(bgr.rows - 1)},
                       stream);
  };
  write_seed("fuzz_jpeg", "seed_q90", prefixed(must(rgbd::codec::encode_jpeg(bgr, 90), "jpeg")));
  write_seed("fuzz_jpeg", "seed_q20", prefixed(must(rgbd::codec::encode_jpeg(bgr, 20), "jpeg")));
  // Other encoders' choices the agent never makes: 4:2:0 chroma, progressive.
  Bytes other;
  cv::imencode(".jpg", bgr, other, {cv::IMWRITE_JPEG_QUALITY, 75});
  write_seed("fuzz_jpeg", "seed_opencv_420", prefixed(other));
  cv::imencode(".jpg", bgr, other, {cv::IMWRITE_JPEG_PROGRESSIVE, 1});
  write_seed("fuzz_jpeg", "seed_progressive", prefixed(other));
}

void frame_message_seeds(const TinyFrame& t) {
  for (rgbd::codec::DepthCodec codec :
       {rgbd::codec::DepthCodec::kPng16, rgbd::codec::DepthCodec::kZstd,
        rgbd::codec::DepthCodec::kRvl}) {
    rgbd::codec::FrameEncoding encoding;
    encoding.depth_codec = codec;
    encoding.color_quality = 50;
    rgbd::codec::EncodedFrame encoded =
        must(rgbd::codec::encode_frame(t.frame, t.camera, encoding, "fr1"), "encode frame");
    encoded.sharpness = 12.5f;
    rgbd_msg::RgbdFrame msg = rgbd::dds::to_msg(encoded);
    msg.stream_id(0x1234567890abcdefULL);
    write_seed("fuzz_frame_message", std::string("seed_") + rgbd::codec::to_string(codec),
               rgbd::fuzz::serialize<rgbd_msg::RgbdFramePubSubType>(msg));
  }
}

rgbd_msg::Vec3 vec(double x, double y, double z) {
  rgbd_msg::Vec3 v;
  v.x(x);
  v.y(y);
  v.z(z);
  return v;
}

void map_request_seeds() {
  const auto request = [](rgbd_msg::MapQueryType type) {
    rgbd_msg::MapRequest r;
    r.client_id("planner-1");
    r.request_id(17);
    r.type(type);
    return r;
  };
  const auto put = [](const std::string& name, const rgbd_msg::MapRequest& r) {
    write_seed("fuzz_map_request", "seed_" + name,
               rgbd::fuzz::serialize<rgbd_msg::MapRequestPubSubType>(r));
  };
  rgbd_msg::MapRequest points = request(rgbd_msg::MAP_QUERY_POINTS);
  for (double z : {0.5, 1.2, 2.0, 2.5}) points.points().push_back(vec(0.0, 0.8, z));
  put("points", points);
  rgbd_msg::MapRequest ray = request(rgbd_msg::MAP_QUERY_RAY);
  ray.origin(vec(0, 0, 0));
  ray.direction(vec(0, 0, 1));
  ray.max_range(5.0);
  put("ray", ray);
  rgbd_msg::MapRequest box = request(rgbd_msg::MAP_QUERY_BOX);
  box.box_min(vec(-0.5, 0.5, 1.0));
  box.box_max(vec(0.5, 1.1, 2.1));
  box.include_voxels(true);
  box.max_voxels(50);
  put("box", box);
  rgbd_msg::MapRequest elevation = request(rgbd_msg::MAP_QUERY_ELEVATION);
  elevation.box_min(vec(-1, -1, -1));
  elevation.box_max(vec(1, 1, 3));
  elevation.cell_size(0.1);
  put("elevation", elevation);
  rgbd_msg::MapRequest step = elevation;
  step.type(rgbd_msg::MAP_QUERY_STEP_HEIGHT);
  put("step_height", step);
  put("full_map", request(rgbd_msg::MAP_QUERY_FULL_MAP));
  put("stats", request(rgbd_msg::MAP_QUERY_STATS));
  rgbd_msg::MapRequest save = request(rgbd_msg::MAP_QUERY_SAVE);
  save.path("map.bt");
  put("save", save);
}

void map_update_seeds() {
  const auto key = [](uint16_t x, uint16_t y, uint16_t z, uint8_t depth) {
    rgbd::VoxelLeaf leaf;
    leaf.x = x;
    leaf.y = y;
    leaf.z = z;
    leaf.depth = depth;
    return rgbd::pack_voxel_key(leaf);
  };
  rgbd::MapUpdateRecord snapshot;
  snapshot.sequence = 1;
  snapshot.kind = rgbd::MapUpdateKind::kSnapshot;
  snapshot.map_version = 3;
  snapshot.graph_version = 1;
  snapshot.resolution = 0.05;
  snapshot.added = {key(32768, 32768, 32770, 16), key(32770, 32768, 32770, 16),
                    key(32768, 32772, 32768, 15)};
  std::sort(snapshot.added.begin(), snapshot.added.end());
  snapshot.occupied_total = snapshot.added.size();
  rgbd::MapUpdateRecord delta;
  delta.sequence = 2;
  delta.kind = rgbd::MapUpdateKind::kDelta;
  delta.from_map_version = 3;
  delta.map_version = 5;
  delta.graph_version = 2;
  delta.resolution = 0.05;
  delta.added = {key(32771, 32768, 32770, 16)};
  delta.removed = {snapshot.added.front()};
  delta.occupied_total = 3;
  rgbd::MapUpdateRecord delta2 = delta;
  delta2.sequence = 3;
  delta2.from_map_version = 5;
  delta2.map_version = 6;
  delta2.added = {};
  delta2.removed = {delta.added.front()};
  delta2.occupied_total = 2;

  const auto framed = [](const std::vector<rgbd::MapUpdateRecord>& records) {
    Bytes out;
    for (const rgbd::MapUpdateRecord& r : records) {
      const Bytes cdr = rgbd::fuzz::serialize<rgbd_msg::MapUpdatePubSubType>(rgbd::dds::to_msg(r));
      out.push_back(static_cast<uint8_t>(cdr.size()));
      out.push_back(static_cast<uint8_t>(cdr.size() >> 8));
      out.insert(out.end(), cdr.begin(), cdr.end());
    }
    return out;
  };
  write_seed("fuzz_map_update", "seed_snapshot", framed({snapshot}));
  write_seed("fuzz_map_update", "seed_snapshot_deltas", framed({snapshot, delta, delta2}));
  write_seed("fuzz_map_update", "seed_gap_then_snapshot", framed({snapshot, delta2, snapshot}));
}

Bytes read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void recording_seeds(const TinyFrame& t) {
  const fs::path tmp = fs::temp_directory_path() / ("fuzz_seed_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  const fs::path path = tmp / "tiny.rgbdrec";
  rgbd::agent::RecordingInfo info;
  info.camera_id = "fr1";
  info.source = "tum:fr1_xyz";
  info.created_unix_ns = 1700000000000000000;
  info.camera = t.camera;
  auto writer = must(rgbd::agent::RecordingWriter::create(path.string(), info), "recording");
  rgbd::codec::FrameEncoding encoding;
  encoding.color_quality = 30;
  for (uint64_t seq = 0; seq < 2; ++seq) {
    encoding.depth_codec =
        seq == 0 ? rgbd::codec::DepthCodec::kRvl : rgbd::codec::DepthCodec::kZstd;
    rgbd::RgbdFrame frame = t.frame;
    frame.sequence = seq;
    frame.stamp_ns += static_cast<int64_t>(seq) * 33000000;
    rgbd::codec::EncodedFrame encoded =
        must(rgbd::codec::encode_frame(frame, t.camera, encoding, "fr1"), "encode frame");
    const rgbd::Status s = writer->append(encoded);
    if (!s) {
      std::fprintf(stderr, "append: %s\n", s.error().c_str());
      std::exit(1);
    }
  }
  const rgbd::Status closed = writer->close();
  if (!closed) {
    std::fprintf(stderr, "close: %s\n", closed.error().c_str());
    std::exit(1);
  }
  const Bytes file = read_file(path);
  write_seed("fuzz_recording", "seed_complete", with_prefix({1}, file));
  // Cut inside the trailer: a recording whose writer died.
  write_seed("fuzz_recording", "seed_cut", with_prefix({1}, Bytes(file.begin(), file.end() - 5)));
  fs::remove_all(tmp);
}

// A map server's resume state: a small tree and two keyframes, as the
// autosave writes it (the fuzz target recomputes the CRC-32 itself, so the
// seed is the state without its last four bytes).
void map_state_seeds() {
  octomap::OcTree tree(0.05);
  for (int i = 0; i < 40; ++i)
    tree.updateNode(octomap::point3d(0.05f * i, 0.1f * (i % 3), 1.0f), i % 4 != 0);
  const std::string tree_ot =
      must(rgbd::map::detail::serialize_tree(tree, rgbd::MapFormat::kFull), "serialize tree");
  rgbd::Pose second = rgbd::Pose::Identity();
  second.translation() = Eigen::Vector3d(0.1, 0.0, 0.2);
  const std::string state = rgbd::map::detail::serialize_resume_state(
      tree_ot, nullptr, {{1, rgbd::Pose::Identity()}, {4, second}}, 9, 3);
  write_seed("fuzz_map_state", "seed_two_keyframes",
             Bytes(state.begin(), state.end() - sizeof(uint32_t)));
  const std::string with_base =
      rgbd::map::detail::serialize_resume_state(tree_ot, &tree_ot, {}, 1, 0);
  write_seed("fuzz_map_state", "seed_base",
             Bytes(with_base.begin(), with_base.end() - sizeof(uint32_t)));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR [DATA_DIR]\n", argv[0]);
    return 2;
  }
  g_out = argv[1];
  const TinyFrame t = tiny_frame(argc > 2 ? argv[2] : "");
  depth_seeds(t);
  jpeg_seeds(t);
  frame_message_seeds(t);
  map_request_seeds();
  map_update_seeds();
  recording_seeds(t);
  map_state_seeds();
  std::printf("seeds written to %s\n", g_out.c_str());
  return 0;
}

#include <cstring>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "clients/viewer/viewer_model.hpp"
#include "common/codecs/encoded_frame.hpp"
#include "common/keyframe_preview.hpp"
#include "common/voxel_key.hpp"

namespace rgbd::viewer {
namespace {

using nlohmann::json;

template <typename T>
T read_at(const std::string& bytes, size_t offset) {
  T value;
  std::memcpy(&value, bytes.data() + offset, sizeof(T));
  return value;
}

struct Recorder {
  std::vector<WireMessagePtr> messages;
  ViewerModel::Sink sink() {
    return [this](const WireMessagePtr& m) { messages.push_back(m); };
  }
};

PoseRecord pose_at(uint64_t seq, double x) {
  PoseRecord p;
  p.seq = seq;
  p.stamp_ns = static_cast<int64_t>(seq) * 33'333'333;
  p.T_world_cam.translation() = Eigen::Vector3d(x, -0.5, 2.0);
  p.state = TrackingState::kTracking;
  p.keyframe_id = 0;
  p.map_matches = 42;
  return p;
}

// A 64x48 frame: depth 1 m everywhere but a 0 (no measurement) column and a
// far column beyond the cloud's range; colour encodes the pixel.
KeyframeRecord make_keyframe(int64_t id) {
  CameraIntrinsics camera;
  camera.width = 64;
  camera.height = 48;
  camera.fx = camera.fy = 50.0;
  camera.cx = 31.5;
  camera.cy = 23.5;
  camera.depth_units_per_metre = 1000.0;
  RgbdFrame frame;
  frame.sequence = 7;
  frame.depth = cv::Mat(48, 64, CV_16UC1, cv::Scalar(1000));
  frame.depth.col(8).setTo(0);
  frame.depth.col(16).setTo(9000);
  frame.color = cv::Mat(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));  // BGR
  frame.depth_units_per_metre = 1000.0;
  codec::FrameEncoding encoding;
  encoding.color_quality = 100;
  auto encoded = codec::encode_frame(frame, camera, encoding, "test");
  EXPECT_TRUE(encoded.ok()) << encoded.error();
  KeyframeRecord k;
  k.id = id;
  k.T_world_cam.translation() = Eigen::Vector3d(1, 2, 3);
  k.frame = *encoded;
  return k;
}

TEST(ViewerModel, EmitsEveryPoseInOrderAsJson) {
  Recorder rec;
  ViewerModel model("v", {}, rec.sink());
  for (uint64_t i = 0; i < 5; ++i) model.on_pose(pose_at(i, 0.1 * i));
  ASSERT_EQ(rec.messages.size(), 5u);
  for (uint64_t i = 0; i < 5; ++i) {
    EXPECT_EQ(rec.messages[i]->seq, i + 1);
    EXPECT_FALSE(rec.messages[i]->binary);
    const json j = json::parse(rec.messages[i]->bytes);
    EXPECT_EQ(j["type"], "pose");
    EXPECT_EQ(j["seq"], i);
    EXPECT_EQ(j["status"], "OK");
    EXPECT_EQ(j["map_matches"], 42);
    EXPECT_NEAR(j["p"][0].get<double>(), 0.1 * i, 1e-6);
    EXPECT_NEAR(j["q"][3].get<double>(), 1.0, 1e-6);
  }
  EXPECT_EQ(model.counters().poses, 5u);
}

TEST(ViewerModel, KeyframeCloudFollowsTheProtocolLayout) {
  Recorder rec;
  CloudOptions options;
  options.pixel_step = 4;
  options.max_range_m = 4.0;
  ViewerModel model("v", options, rec.sink());
  ASSERT_TRUE(model.on_keyframe(make_keyframe(3)).ok());
  ASSERT_EQ(rec.messages.size(), 1u);
  const std::string& b = rec.messages[0]->bytes;
  ASSERT_TRUE(rec.messages[0]->binary);
  EXPECT_EQ(read_at<uint32_t>(b, 0), 1u);
  const uint32_t n = read_at<uint32_t>(b, 4);
  // 16 x 12 sampled pixels; columns 8 (no depth) and 16 (beyond range) left out.
  EXPECT_EQ(n, 16u * 12u - 2u * 12u);
  ASSERT_EQ(b.size(), 44u + 15u * n);
  EXPECT_EQ(read_at<double>(b, 8), 3.0);
  EXPECT_FLOAT_EQ(read_at<float>(b, 16), 1.0f);
  EXPECT_FLOAT_EQ(read_at<float>(b, 24), 3.0f);
  EXPECT_FLOAT_EQ(read_at<float>(b, 40), 1.0f);  // qw
  // The first point is pixel (0, 0) at 1 m.
  EXPECT_NEAR(read_at<float>(b, 44), (0 - 31.5) / 50.0, 1e-5);
  EXPECT_NEAR(read_at<float>(b, 48), (0 - 23.5) / 50.0, 1e-5);
  EXPECT_NEAR(read_at<float>(b, 52), 1.0, 1e-6);
  // Colour as RGB (JPEG at quality 100 is within a few levels).
  const size_t rgb = 44 + 12 * size_t{n};
  EXPECT_NEAR(static_cast<uint8_t>(b[rgb]), 30, 3);
  EXPECT_NEAR(static_cast<uint8_t>(b[rgb + 1]), 20, 3);
  EXPECT_NEAR(static_cast<uint8_t>(b[rgb + 2]), 10, 3);
  EXPECT_EQ(model.counters().cloud_points, n);
}

TEST(ViewerModel, RefusesAnUndecodableKeyframeAndCountsIt) {
  Recorder rec;
  ViewerModel model("v", {}, rec.sink());
  KeyframeRecord k = make_keyframe(1);
  k.frame.color.resize(k.frame.color.size() / 3);
  const Status s = model.on_keyframe(k);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.error().find("keyframe 1"), std::string::npos) << s.error();
  EXPECT_TRUE(rec.messages.empty());
  EXPECT_EQ(model.counters().keyframes_refused, 1u);
  EXPECT_EQ(model.counters().keyframes, 0u);
}

// The preview the SLAM server publishes for a keyframe: from the frame it
// decoded, every `step`-th pixel.
KeyframePreviewRecord preview_of(const KeyframeRecord& k, int step) {
  auto frame = codec::decode_frame(k.frame);
  EXPECT_TRUE(frame.ok()) << frame.error();
  auto p = make_keyframe_preview(*frame, k.frame.camera, step);
  EXPECT_TRUE(p.ok()) << p.error();
  p->id = k.id;
  p->T_world_cam = k.T_world_cam;
  return *p;
}

TEST(ViewerModel, CloudFromThePreviewIsTheCloudFromTheDecodedFrame) {
  const KeyframeRecord k = make_keyframe(3);
  for (int pixel_step : {4, 8, 12}) {
    SCOPED_TRACE("pixel_step " + std::to_string(pixel_step));
    CloudOptions options;
    options.pixel_step = pixel_step;
    Recorder decoded, previewed;
    ViewerModel from_frame("v", options, decoded.sink());
    ViewerModel from_preview("v", options, previewed.sink());
    ASSERT_TRUE(from_frame.on_keyframe(k).ok());
    // The server's preview at step 4; the viewer takes every (pixel_step / 4)-th pixel.
    ASSERT_TRUE(from_preview.on_keyframe_preview(preview_of(k, 4)).ok());
    ASSERT_EQ(decoded.messages.size(), 1u);
    ASSERT_EQ(previewed.messages.size(), 1u);
    EXPECT_GT(read_at<uint32_t>(decoded.messages[0]->bytes, 4), 0u);
    EXPECT_EQ(previewed.messages[0]->bytes, decoded.messages[0]->bytes);
    EXPECT_EQ(from_preview.counters().keyframes, 1u);
    EXPECT_EQ(from_preview.counters().cloud_points, from_frame.counters().cloud_points);
  }
}

TEST(ViewerModel, AStepThatIsNoMultipleOfThePreviewsIsRoundedUp) {
  const KeyframeRecord k = make_keyframe(3);
  CloudOptions fine, rounded;
  fine.pixel_step = 6;  // not a multiple of the preview's 4: every 2nd preview pixel, step 8
  rounded.pixel_step = 8;
  Recorder a, b;
  ViewerModel model_a("v", fine, a.sink());
  ViewerModel model_b("v", rounded, b.sink());
  ASSERT_TRUE(model_a.on_keyframe_preview(preview_of(k, 4)).ok());
  ASSERT_TRUE(model_b.on_keyframe(k).ok());
  ASSERT_EQ(a.messages.size(), 1u);
  ASSERT_EQ(b.messages.size(), 1u);
  EXPECT_EQ(a.messages[0]->bytes, b.messages[0]->bytes);
}

TEST(ViewerModel, RefusesAnInconsistentPreviewAndCountsIt) {
  Recorder rec;
  ViewerModel model("v", {}, rec.sink());
  KeyframePreviewRecord p = preview_of(make_keyframe(2), 4);
  p.depth.pop_back();
  const Status s = model.on_keyframe_preview(p);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.error().find("keyframe 2"), std::string::npos) << s.error();
  EXPECT_TRUE(rec.messages.empty());
  EXPECT_EQ(model.counters().keyframes_refused, 1u);
  EXPECT_EQ(model.counters().keyframes, 0u);
}

uint64_t key(uint16_t x, uint16_t y, uint16_t z) {
  return pack_voxel_key({x, y, z, kVoxelTreeDepth});
}

MapUpdateRecord snapshot_of(uint64_t seq, uint64_t version, std::vector<uint64_t> keys) {
  MapUpdateRecord r;
  r.sequence = seq;
  r.kind = MapUpdateKind::kSnapshot;
  r.map_version = version;
  r.resolution = 0.05;
  r.added = std::move(keys);
  r.occupied_total = r.added.size();
  return r;
}

MapUpdateRecord delta_of(uint64_t seq, uint64_t from, uint64_t to, std::vector<uint64_t> added,
                         std::vector<uint64_t> removed, uint64_t total) {
  MapUpdateRecord r;
  r.sequence = seq;
  r.kind = MapUpdateKind::kDelta;
  r.from_map_version = from;
  r.map_version = to;
  r.resolution = 0.05;
  r.added = std::move(added);
  r.removed = std::move(removed);
  r.occupied_total = total;
  return r;
}

struct VoxelMessage {
  uint32_t flags;
  double version;
  std::vector<double> added, removed;
};

VoxelMessage parse_voxels(const std::string& b) {
  EXPECT_EQ(read_at<uint32_t>(b, 0), 2u);
  VoxelMessage m;
  m.flags = read_at<uint32_t>(b, 4);
  m.version = read_at<double>(b, 8);
  EXPECT_EQ(read_at<double>(b, 16), 0.05);
  const uint32_t na = read_at<uint32_t>(b, 24), nr = read_at<uint32_t>(b, 28);
  EXPECT_EQ(b.size(), 32u + 8u * (na + nr));
  for (uint32_t i = 0; i < na; ++i) m.added.push_back(read_at<double>(b, 32 + 8 * i));
  for (uint32_t i = 0; i < nr; ++i) m.removed.push_back(read_at<double>(b, 32 + 8 * (na + i)));
  return m;
}

TEST(ViewerModel, MapUpdatesBecomeAResetThenIncrementalVoxelMessages) {
  Recorder rec;
  ViewerModel model("v", {}, rec.sink());
  // A delta before any snapshot (history replay) is ignored, not shown.
  EXPECT_TRUE(model.on_map_update(delta_of(1, 1, 2, {key(1, 1, 1)}, {}, 1)).ok());
  EXPECT_TRUE(rec.messages.empty());
  ASSERT_TRUE(model.on_map_update(snapshot_of(2, 2, {key(1, 1, 1), key(2, 1, 1)})).ok());
  ASSERT_TRUE(model.on_map_update(delta_of(3, 2, 3, {key(3, 1, 1)}, {key(1, 1, 1)}, 2)).ok());
  ASSERT_EQ(rec.messages.size(), 2u);
  const VoxelMessage reset = parse_voxels(rec.messages[0]->bytes);
  EXPECT_EQ(reset.flags, 1u);
  EXPECT_EQ(reset.version, 2.0);
  EXPECT_EQ(reset.added, (std::vector<double>{double(key(1, 1, 1)), double(key(2, 1, 1))}));
  const VoxelMessage delta = parse_voxels(rec.messages[1]->bytes);
  EXPECT_EQ(delta.flags, 0u);
  EXPECT_EQ(delta.added, (std::vector<double>{double(key(3, 1, 1))}));
  EXPECT_EQ(delta.removed, (std::vector<double>{double(key(1, 1, 1))}));
  // A gap is refused with the reason and counted; nothing reaches browsers.
  EXPECT_FALSE(model.on_map_update(delta_of(5, 7, 8, {}, {key(2, 1, 1)}, 1)).ok());
  EXPECT_EQ(rec.messages.size(), 2u);
  const ViewerCounters c = model.counters();
  EXPECT_EQ(c.map_gaps, 1u);
  EXPECT_EQ(c.map_updates, 2u);
  EXPECT_EQ(c.map_updates_ignored, 1u);
  EXPECT_EQ(c.voxels, 2u);
  EXPECT_EQ(c.map_version, 3u);
}

TEST(ViewerModel, SnapshotHoldsTheWholeStateAndTheLastLiveSeq) {
  Recorder rec;
  CloudOptions options;
  options.max_poses = 3;
  ViewerModel model("lab", options, rec.sink());
  for (uint64_t i = 0; i < 5; ++i) model.on_pose(pose_at(i, 0.1 * i));
  ASSERT_TRUE(model.on_keyframe(make_keyframe(0)).ok());
  GraphRecord g;
  g.version = 4;
  g.keyframes.push_back({0, 0, Pose::Identity()});
  model.on_graph(g);
  GraphRecord older = g;
  older.version = 3;
  model.on_graph(older);  // older than shown: no message
  ASSERT_TRUE(model.on_map_update(snapshot_of(1, 9, {key(5, 5, 5)})).ok());
  ProcessStatusRecord st;
  st.process = "slam_server";
  st.frames_in = 10;
  st.rejected["corrupt_depth"] = 2;
  model.on_status(st);
  ASSERT_EQ(rec.messages.size(), 9u);

  const Snapshot s = model.snapshot(17);
  EXPECT_EQ(s.last_seq, 9u);
  ASSERT_GE(s.messages.size(), 7u);
  const json hello = json::parse(s.messages.front()->bytes);
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["session"], 17);
  EXPECT_EQ(hello["viewer"], "lab");
  EXPECT_EQ(json::parse(s.messages.back()->bytes)["type"], "snapshot_end");
  std::vector<std::string> order;
  for (const auto& m : s.messages) {
    if (m->binary) {
      order.push_back(read_at<uint32_t>(m->bytes, 0) == 1 ? "cloud" : "voxels");
    } else {
      order.push_back(json::parse(m->bytes)["type"]);
    }
  }
  EXPECT_EQ(order, (std::vector<std::string>{"hello", "trajectory", "cloud", "graph", "voxels",
                                             "status", "snapshot_end"}));
  // Only the newest max_poses poses are kept for late browsers.
  const json trajectory = json::parse(s.messages[1]->bytes);
  ASSERT_EQ(trajectory["poses"].size(), 3u);
  EXPECT_EQ(trajectory["poses"][0][0], 2);
  EXPECT_EQ(trajectory["poses"][2][9], "OK");
  EXPECT_EQ(model.counters().poses_dropped_old, 2u);
  const json status = json::parse(s.messages[5]->bytes);
  EXPECT_EQ(status["rejected"]["corrupt_depth"], 2);
  EXPECT_EQ(parse_voxels(s.messages[4]->bytes).flags, 1u);
}

TEST(ViewerModel, CountersJsonCarriesBrowserCounters) {
  ViewerModel model("v", {}, nullptr);
  model.on_pose(pose_at(0, 0));
  const json j = json::parse(model.counters_json({3, 1}, 2.5));
  EXPECT_EQ(j["type"], "counters");
  EXPECT_EQ(j["browsers"], 3);
  EXPECT_EQ(j["resyncs"], 1);
  EXPECT_EQ(j["poses"], 1);
  EXPECT_EQ(j["uptime_s"], 2.5);
}

TEST(ViewerModel, PosesTheSnapshotAndTheCountersNameTheMapFrame) {
  Recorder rec;
  ViewerModel model("v", {}, rec.sink());
  model.on_pose(pose_at(0, 0));  // a hand-held camera: the first camera's frame
  PoseRecord up = pose_at(1, 0.1);
  up.frame_id = "map";
  up.gravity_aligned = true;
  model.on_pose(up);
  ASSERT_EQ(rec.messages.size(), 2u);
  EXPECT_EQ(json::parse(rec.messages[0]->bytes)["gravity_aligned"], false);
  const json live = json::parse(rec.messages[1]->bytes);
  EXPECT_EQ(live["frame"], "map");
  EXPECT_EQ(live["gravity_aligned"], true);
  const Snapshot s = model.snapshot(1);
  const json trajectory = json::parse(s.messages[1]->bytes);
  ASSERT_EQ(trajectory["type"], "trajectory");
  EXPECT_EQ(trajectory["gravity_aligned"], true);
  EXPECT_EQ(trajectory["frame"], "map");
  const json counters = json::parse(model.counters_json({0, 0}, 1.0));
  EXPECT_EQ(counters["gravity_aligned"], true);
}

}  // namespace
}  // namespace rgbd::viewer

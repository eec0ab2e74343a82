#include <cstring>
#include <string>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "clients/viewer/foxglove_channels.hpp"
#include "clients/viewer/viewer_model.hpp"
#include "common/codecs/encoded_frame.hpp"
#include "common/voxel_key.hpp"
#include "foxglove/FrameTransform.pb.h"
#include "foxglove/PointCloud.pb.h"
#include "foxglove/PosesInFrame.pb.h"
#include "tests/base64.hpp"

namespace rgbd::viewer::foxglove {
namespace {

using nlohmann::json;
constexpr uint32_t kAll = ~0u;

// The model's messages, as slam_viewer's sink hands them over.
struct Feed {
  ChannelState state{ChannelOptions{}};
  std::vector<Outgoing> out;
  uint32_t wanted = kAll;
  ViewerModel model{"v", {}, [this](const WireMessagePtr& m) { state.on_wire(m, wanted, out); }};
};

PoseRecord pose_at(uint64_t seq, double x) {
  PoseRecord p;
  p.seq = seq;
  p.stamp_ns = 1'000'000'000 + static_cast<int64_t>(seq) * 33'333'333;
  p.T_world_cam.translation() = Eigen::Vector3d(x, -0.5, 2.0);
  p.state = TrackingState::kTracking;
  return p;
}

KeyframeRecord make_keyframe(int64_t id) {
  CameraIntrinsics camera;
  camera.width = 64;
  camera.height = 48;
  camera.fx = camera.fy = 50.0;
  camera.cx = 31.5;
  camera.cy = 23.5;
  camera.depth_units_per_metre = 1000.0;
  RgbdFrame frame;
  frame.depth = cv::Mat(48, 64, CV_16UC1, cv::Scalar(1000));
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

std::vector<Outgoing> on(const std::vector<Outgoing>& all, uint32_t channel) {
  std::vector<Outgoing> r;
  for (const Outgoing& o : all)
    if (o.channel == channel) r.push_back(o);
  return r;
}

TEST(FoxgloveChannels, EverySchemaIsAFileDescriptorSetWithItsMessage) {
  ASSERT_EQ(channels().size(), kChannelCount);
  for (const ChannelInfo& c : channels()) {
    SCOPED_TRACE(c.topic);
    if (c.encoding == "json") {
      EXPECT_TRUE(json::accept(c.schema));
      continue;
    }
    EXPECT_EQ(c.encoding, "protobuf");
    EXPECT_EQ(c.schema_encoding, "protobuf");
    EXPECT_EQ(c.schema_name.rfind("foxglove.", 0), 0u);
    google::protobuf::FileDescriptorSet set;
    ASSERT_TRUE(set.ParseFromString(test::base64_decode(c.schema)));
    // A pool built from the set alone (imports first) knows the message.
    google::protobuf::DescriptorPool pool;
    for (const auto& file : set.file()) ASSERT_NE(pool.BuildFile(file), nullptr) << file.name();
    EXPECT_NE(pool.FindMessageTypeByName(c.schema_name), nullptr);
  }
  EXPECT_EQ(base64("ab"), "YWI=");
  EXPECT_EQ(base64("abc"), "YWJj");
  EXPECT_EQ(base64("abcd"), "YWJjZA==");
}

TEST(FoxgloveChannels, EveryPoseIsATransformAndTheStateIsTheLatest) {
  Feed f;
  for (uint64_t i = 0; i < 4; ++i) f.model.on_pose(pose_at(i, 0.5 * i));
  const auto transforms = on(f.out, kTransform);
  ASSERT_EQ(transforms.size(), 4u);
  ::foxglove::FrameTransform t;
  ASSERT_TRUE(t.ParseFromString(*transforms.back().payload));
  EXPECT_EQ(t.parent_frame_id(), "map");
  EXPECT_EQ(t.child_frame_id(), "camera");
  EXPECT_FLOAT_EQ(t.translation().x(), 1.5f);
  EXPECT_FLOAT_EQ(t.rotation().w(), 1.0f);
  EXPECT_EQ(transforms.back().log_time_ns, 1'000'000'000u + 3 * 33'333'333u);

  std::vector<Outgoing> state;
  f.state.state(kTransform, state);
  ASSERT_EQ(state.size(), 1u);
  EXPECT_EQ(*state[0].payload, *transforms.back().payload);

  // The trajectory is coalesced: one message per flush, with every pose.
  f.out.clear();
  f.state.flush(kAll, f.out);
  f.state.flush(kAll, f.out);
  ASSERT_EQ(on(f.out, kTrajectory).size(), 1u);
  ::foxglove::PosesInFrame traj;
  ASSERT_TRUE(traj.ParseFromString(*on(f.out, kTrajectory)[0].payload));
  EXPECT_EQ(traj.poses_size(), 4);
  EXPECT_FLOAT_EQ(traj.poses(3).position().x(), 1.5f);

  // Nobody subscribed: nothing is encoded.
  f.out.clear();
  f.wanted = 0;
  f.model.on_pose(pose_at(9, 0));
  EXPECT_TRUE(f.out.empty());
}

TEST(FoxgloveChannels, CloudsAreSentAgainOnlyWhenTheGraphMovesThem) {
  Feed f;
  ASSERT_TRUE(f.model.on_keyframe(make_keyframe(3)));
  auto clouds = on(f.out, kCloud);
  ASSERT_EQ(clouds.size(), 1u);
  ::foxglove::PointCloud cloud;
  ASSERT_TRUE(cloud.ParseFromString(*clouds[0].payload));
  EXPECT_EQ(cloud.point_stride(), 16u);
  ASSERT_GT(cloud.data().size(), 0u);
  ASSERT_EQ(cloud.data().size() % 16, 0u);
  EXPECT_FLOAT_EQ(cloud.pose().position().x(), 1.0f);
  // Colour: RGB of the BGR (10, 20, 30) image, JPEG at quality 100 within a step or two.
  EXPECT_NEAR(static_cast<uint8_t>(cloud.data()[12]), 30, 3);
  EXPECT_NEAR(static_cast<uint8_t>(cloud.data()[14]), 10, 3);
  EXPECT_EQ(static_cast<uint8_t>(cloud.data()[15]), 255);
  float z;
  std::memcpy(&z, cloud.data().data() + 8, 4);
  EXPECT_NEAR(z, 1.0f, 1e-6);

  GraphRecord graph;
  graph.version = 1;
  KeyframePoseRecord k;
  k.keyframe_id = 3;
  k.T_world_cam.translation() = Eigen::Vector3d(1.0001, 2, 3);  // 0.1 mm: not moved
  graph.keyframes.push_back(k);
  f.out.clear();
  f.model.on_graph(graph);
  EXPECT_TRUE(on(f.out, kCloud).empty());
  graph.version = 2;
  graph.keyframes[0].T_world_cam.translation() = Eigen::Vector3d(1.5, 2, 3);
  f.model.on_graph(graph);
  clouds = on(f.out, kCloud);
  ASSERT_EQ(clouds.size(), 1u);
  ASSERT_TRUE(cloud.ParseFromString(*clouds[0].payload));
  EXPECT_FLOAT_EQ(cloud.pose().position().x(), 1.5f);

  // A late subscriber gets every cloud in its current place.
  ASSERT_TRUE(f.model.on_keyframe(make_keyframe(4)));
  std::vector<Outgoing> state;
  f.state.state(kCloud, state);
  ASSERT_EQ(state.size(), 2u);
  ASSERT_TRUE(cloud.ParseFromString(*state[0].payload));
  EXPECT_FLOAT_EQ(cloud.pose().position().x(), 1.5f);
  EXPECT_EQ(f.state.keyframes(), 2u);
}

TEST(FoxgloveChannels, VoxelsFollowResetsAndDeltas) {
  ChannelState state{ChannelOptions{}};
  std::vector<Outgoing> out;
  auto key = [](uint16_t x) { return pack_voxel_key(VoxelLeaf{x, 32768, 32768, 16}); };
  auto wire = [](std::string bytes) {
    auto m = std::make_shared<WireMessage>();
    m->binary = true;
    m->bytes = std::move(bytes);
    return WireMessagePtr(m);
  };
  state.on_wire(wire(encode_voxels(true, 1, 0.05, {key(32768), key(32769), key(32770)}, {})), kAll,
                out);
  state.on_wire(wire(encode_voxels(false, 2, 0.05, {key(32771)}, {key(32768)})), kAll, out);
  EXPECT_TRUE(out.empty());  // coalesced until the flush
  state.flush(kAll, out);
  ASSERT_EQ(out.size(), 1u);
  ::foxglove::PointCloud cloud;
  ASSERT_TRUE(cloud.ParseFromString(*out[0].payload));
  ASSERT_EQ(cloud.data().size(), 3u * 16);
  float min_x = 1e9f, size = 0;
  for (size_t i = 0; i < 3; ++i) {
    float x;
    std::memcpy(&x, cloud.data().data() + 16 * i, 4);
    min_x = std::min(min_x, x);
    std::memcpy(&size, cloud.data().data() + 16 * i + 12, 4);
  }
  EXPECT_NEAR(min_x, 0.075f, 1e-6);  // key 32769: the second voxel's centre
  EXPECT_NEAR(size, 0.05f, 1e-6);
  EXPECT_EQ(state.voxels(), 3u);

  // A reset replaces the set; a broken message is refused and changes nothing.
  state.on_wire(wire(encode_voxels(true, 3, 0.05, {key(32768)}, {})), kAll, out);
  state.on_wire(wire(std::string("\x02\0\0\0\0\0\0\0", 8)), kAll, out);
  EXPECT_EQ(state.voxels(), 1u);
  EXPECT_EQ(state.counters().refused, 1u);
}

}  // namespace
}  // namespace rgbd::viewer::foxglove

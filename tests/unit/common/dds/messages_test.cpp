// ToMsg/FromMsg of every topic: exact round trips, and refusal of what a
// receiver cannot use.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/dds/frame_messages.hpp"
#include "common/dds/slam_messages.hpp"
#include "common/keyframe_preview.hpp"

namespace rgbd::dds {
namespace {

codec::EncodedFrame sample_frame() {
  codec::EncodedFrame f;
  f.sequence = 42;
  f.stamp_ns = 1305031102175304000;
  f.depth_stamp_ns = 1305031102160407000;
  f.camera_id = "xtion_front";
  f.camera.fx = 517.3;
  f.camera.fy = 516.5;
  f.camera.cx = 318.6;
  f.camera.cy = 255.3;
  f.camera.distortion = {0.2624, -0.9531, -0.0054, 0.0026, 1.1633};
  f.camera.depth_units_per_metre = 5000.0;
  f.color_codec = codec::ColorCodec::kJpeg;
  f.color = {1, 2, 3, 4, 5};
  f.depth_codec = codec::DepthCodec::kRvl;
  f.depth = {9, 8, 7};
  f.sharpness = 12.5f;
  return f;
}

Pose sample_pose() {
  Pose p = Pose::Identity();
  p.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(1.25, -0.5, 2.0);
  return p;
}

TEST(WireMessages, FrameRoundTripIsExact) {
  const codec::EncodedFrame f = sample_frame();
  for (codec::DepthCodec depth :
       {codec::DepthCodec::kPng16, codec::DepthCodec::kZstd, codec::DepthCodec::kRvl}) {
    codec::EncodedFrame in = f;
    in.depth_codec = depth;
    auto out = from_msg(to_msg(in));
    ASSERT_TRUE(out.ok()) << out.error();
    EXPECT_EQ(out->sequence, in.sequence);
    EXPECT_EQ(out->stamp_ns, in.stamp_ns);
    EXPECT_EQ(out->depth_stamp_ns, in.depth_stamp_ns);
    EXPECT_EQ(out->camera_id, in.camera_id);
    EXPECT_EQ(out->camera.fx, in.camera.fx);
    EXPECT_EQ(out->camera.cy, in.camera.cy);
    EXPECT_EQ(out->camera.distortion, in.camera.distortion);
    EXPECT_EQ(out->camera.depth_units_per_metre, in.camera.depth_units_per_metre);
    EXPECT_EQ(out->depth_codec, depth);
    EXPECT_EQ(out->color, in.color);
    EXPECT_EQ(out->depth, in.depth);
    EXPECT_EQ(out->sharpness, in.sharpness);
  }
}

TEST(WireMessages, TheAccelerometerAndTheRobotsMountingRoundTripExactly) {
  codec::EncodedFrame in = sample_frame();
  auto bare = from_msg(to_msg(in));
  ASSERT_TRUE(bare.ok()) << bare.error();
  EXPECT_FALSE(bare->specific_force_cam.has_value());
  EXPECT_FALSE(bare->mounting.has_value());

  in.specific_force_cam = Eigen::Vector3d(0.125, -9.75, 1.5);
  in.mounting = codec::EncodedFrame::Mounting{sample_pose(), true};
  auto out = from_msg(to_msg(in));
  ASSERT_TRUE(out.ok()) << out.error();
  ASSERT_TRUE(out->specific_force_cam.has_value());
  EXPECT_EQ(*out->specific_force_cam, *in.specific_force_cam);
  ASSERT_TRUE(out->mounting.has_value());
  EXPECT_TRUE(out->mounting->T_base_camera.isApprox(in.mounting->T_base_camera, 1e-12));
  EXPECT_TRUE(out->mounting->gravity_from_mounting);
  EXPECT_TRUE(out->mounting_error.empty());

  // A broken mounting on the wire is not taken; the reason stays for the intake.
  rgbd_msg::RgbdFrame msg = to_msg(in);
  msg.T_base_camera().orientation().w(3.0);
  auto broken = from_msg(msg);
  ASSERT_TRUE(broken.ok()) << broken.error();
  EXPECT_FALSE(broken->mounting.has_value());
  EXPECT_NE(broken->mounting_error.find("not unit length"), std::string::npos)
      << broken->mounting_error;
}

TEST(WireMessages, ThePoseNamesItsFrameAndCarriesTheBase) {
  PoseRecord pose;
  pose.T_world_cam = sample_pose();
  pose.T_map_base = sample_pose().inverse();
  pose.frame_id = "odom_map";
  pose.gravity_aligned = true;
  auto p = from_msg(to_msg(pose));
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_EQ(p->frame_id, "odom_map");
  EXPECT_TRUE(p->gravity_aligned);
  EXPECT_TRUE(p->T_map_base.isApprox(pose.T_map_base, 1e-12));
}

TEST(WireMessages, FrameWithUnknownCodecIsRefused) {
  rgbd_msg::RgbdFrame msg = to_msg(sample_frame());
  msg.depth_codec(rgbd_msg::DEPTH_CODEC_RVL_ZSTD);  // in the contract, not in this build
  EXPECT_FALSE(from_msg(msg).ok());
  msg = to_msg(sample_frame());
  msg.color_codec(static_cast<rgbd_msg::ColorCodec>(77));
  auto out = from_msg(msg);
  ASSERT_FALSE(out.ok());
  EXPECT_NE(out.error().find("colour codec"), std::string::npos);
}

TEST(WireMessages, OversizedImageDimensionsBecomeInvalid) {
  rgbd_msg::RgbdFrame msg = to_msg(sample_frame());
  msg.intrinsics().width(0xFFFFFFFFu);
  auto out = from_msg(msg);
  ASSERT_TRUE(out.ok());
  EXPECT_FALSE(out->camera.validate().ok());
}

TEST(WireMessages, StatusRoundTripKeepsRejectionsByReason) {
  ProcessStatusRecord s;
  s.process = "slam_server";
  s.stamp_ns = 7;
  s.frames_in = 10;
  s.frames_out = 8;
  s.dropped = 1;
  s.rejected = {{"corrupt_color", 1}, {"duplicate_seq", 1}};
  const ProcessStatusRecord out = from_msg(to_msg(s));
  EXPECT_EQ(out.process, s.process);
  EXPECT_EQ(out.frames_in, 10u);
  EXPECT_EQ(out.frames_out, 8u);
  EXPECT_EQ(out.dropped, 1u);
  EXPECT_EQ(out.rejected, s.rejected);
  EXPECT_EQ(out.rejected_total(), 2u);
}

TEST(WireMessages, PoseKeyframeAndGraphRoundTrip) {
  PoseRecord pose;
  pose.seq = 3;
  pose.stamp_ns = 99;
  pose.T_world_cam = sample_pose();
  pose.state = TrackingState::kMapOnly;
  pose.keyframe_id = 2;
  pose.map_matches = 150;
  auto p = from_msg(to_msg(pose));
  ASSERT_TRUE(p.ok()) << p.error();
  EXPECT_EQ(p->seq, 3u);
  EXPECT_EQ(p->state, TrackingState::kMapOnly);
  EXPECT_EQ(p->keyframe_id, 2);
  EXPECT_EQ(p->map_matches, 150u);
  EXPECT_TRUE(p->T_world_cam.isApprox(pose.T_world_cam, 1e-12));

  KeyframeRecord kf;
  kf.id = 4;
  kf.T_world_cam = sample_pose();
  kf.frame = sample_frame();
  auto k = from_msg(to_msg(kf));
  ASSERT_TRUE(k.ok()) << k.error();
  EXPECT_EQ(k->id, 4);
  EXPECT_EQ(k->frame.sequence, kf.frame.sequence);
  EXPECT_EQ(k->frame.stamp_ns, kf.frame.stamp_ns);
  EXPECT_EQ(k->frame.color, kf.frame.color);
  EXPECT_EQ(k->frame.depth, kf.frame.depth);
  EXPECT_EQ(k->frame.depth_codec, kf.frame.depth_codec);
  EXPECT_EQ(k->frame.camera.fx, kf.frame.camera.fx);
  EXPECT_TRUE(k->T_world_cam.isApprox(kf.T_world_cam, 1e-12));

  GraphRecord g;
  g.version = 17;
  g.stamp_ns = 5;
  g.keyframes = {{0, 10, Pose::Identity()}, {1, 20, sample_pose()}};
  auto out = from_msg(to_msg(g));
  ASSERT_TRUE(out.ok()) << out.error();
  EXPECT_EQ(out->version, 17u);
  ASSERT_EQ(out->keyframes.size(), 2u);
  EXPECT_EQ(out->keyframes[1].keyframe_id, 1);
  EXPECT_EQ(out->keyframes[1].stamp_ns, 20);
  EXPECT_TRUE(out->keyframes[1].T_world_cam.isApprox(sample_pose(), 1e-12));
}

// A 10x7 frame at step 3: a 4x3 preview of pixels (0, 3, 6, 9) x (0, 3, 6).
TEST(WireMessages, KeyframePreviewSamplesTheFrameAndRoundTrips) {
  CameraIntrinsics camera;
  camera.width = 10;
  camera.height = 7;
  RgbdFrame frame;
  frame.sequence = 12;
  frame.stamp_ns = 345;
  frame.depth = cv::Mat(7, 10, CV_16UC1);
  frame.color = cv::Mat(7, 10, CV_8UC3);
  for (int v = 0; v < 7; ++v) {
    for (int u = 0; u < 10; ++u) {
      frame.depth.at<uint16_t>(v, u) = static_cast<uint16_t>(100 * v + u);
      frame.color.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uint8_t>(u), static_cast<uint8_t>(v),
                                                  static_cast<uint8_t>(u + v));  // BGR
    }
  }
  auto made = make_keyframe_preview(frame, camera, 3);
  ASSERT_TRUE(made.ok()) << made.error();
  made->id = 5;
  made->T_world_cam = sample_pose();
  EXPECT_EQ(made->width, 4);
  EXPECT_EQ(made->height, 3);
  ASSERT_EQ(made->depth.size(), 12u);
  EXPECT_EQ(made->depth[0], 0);
  EXPECT_EQ(made->depth[3], 9);     // pixel (9, 0)
  EXPECT_EQ(made->depth[5], 303);   // pixel (3, 3)
  EXPECT_EQ(made->depth[11], 609);  // pixel (9, 6)
  EXPECT_EQ(made->rgb[3 * 5], 6);   // R = u + v of pixel (3, 3)
  EXPECT_EQ(made->rgb[3 * 5 + 1], 3);
  EXPECT_EQ(made->rgb[3 * 5 + 2], 3);
  EXPECT_EQ(made->frame_seq, 12u);

  auto back = from_msg(to_msg(*made));
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->id, 5);
  EXPECT_EQ(back->frame_seq, 12u);
  EXPECT_EQ(back->stamp_ns, 345);
  EXPECT_EQ(back->step, 3);
  EXPECT_EQ(back->depth, made->depth);
  EXPECT_EQ(back->rgb, made->rgb);
  EXPECT_EQ(back->camera.width, 10);
  EXPECT_TRUE(back->T_world_cam.isApprox(sample_pose(), 1e-12));

  // Sizes that do not fit the camera, a bad step, missing pixels: refused.
  rgbd_msg::KeyframePreview msg = to_msg(*made);
  msg.width(5);
  EXPECT_FALSE(from_msg(msg).ok());
  msg = to_msg(*made);
  msg.step(0);
  EXPECT_FALSE(from_msg(msg).ok());
  msg = to_msg(*made);
  msg.depth().pop_back();
  EXPECT_FALSE(from_msg(msg).ok());
  msg = to_msg(*made);
  msg.rgb().resize(5);
  EXPECT_FALSE(from_msg(msg).ok());
  msg = to_msg(*made);
  msg.intrinsics().fx(0.0);
  EXPECT_FALSE(from_msg(msg).ok());
  // A frame that does not match the camera makes no preview.
  camera.width = 11;
  EXPECT_FALSE(make_keyframe_preview(frame, camera, 3).ok());
  EXPECT_FALSE(make_keyframe_preview(frame, camera, 0).ok());
}

TEST(WireMessages, BrokenPosesAreRefused) {
  rgbd_msg::TrackedPose msg = to_msg(PoseRecord{});
  msg.pose().position().x(std::numeric_limits<double>::quiet_NaN());
  EXPECT_FALSE(from_msg(msg).ok());
  msg = to_msg(PoseRecord{});
  msg.pose().orientation().w(2.0);
  EXPECT_FALSE(from_msg(msg).ok());
  msg = to_msg(PoseRecord{});
  msg.status(static_cast<rgbd_msg::TrackingStatus>(9));
  EXPECT_FALSE(from_msg(msg).ok());
  GraphRecord g;
  g.keyframes = {{0, 0, Pose::Identity()}};
  rgbd_msg::OptimizedGraph gm = to_msg(g);
  gm.keyframes()[0].pose().orientation().x(0.5);
  EXPECT_FALSE(from_msg(gm).ok());
}

}  // namespace
}  // namespace rgbd::dds

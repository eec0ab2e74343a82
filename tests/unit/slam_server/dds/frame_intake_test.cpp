// FrameIntake: every kind of bad frame from the wire is refused and counted
// by reason; good frames decode exactly.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/codecs/encoded_frame.hpp"
#include "slam_server/dds/frame_intake.hpp"

namespace rgbd::slam {
namespace {

CameraIntrinsics small_camera() {
  CameraIntrinsics c;
  c.width = 64;
  c.height = 48;
  c.fx = c.fy = 50.0;
  c.cx = 31.5;
  c.cy = 23.5;
  c.depth_units_per_metre = 5000.0;
  return c;
}

codec::EncodedFrame encoded(uint64_t seq) {
  const CameraIntrinsics camera = small_camera();
  RgbdFrame frame;
  frame.sequence = seq;
  frame.stamp_ns = static_cast<int64_t>(seq) * 33'333'333;
  frame.color = cv::Mat(camera.height, camera.width, CV_8UC3);
  frame.depth = cv::Mat(camera.height, camera.width, CV_16UC1);
  cv::randu(frame.color, 0, 255);
  cv::randu(frame.depth, 0, 20000);
  auto e = codec::encode_frame(frame, camera, codec::FrameEncoding{}, "cam");
  EXPECT_TRUE(e.ok()) << e.error();
  return *e;
}

TEST(FrameIntake, AcceptsGoodFramesAndDecodesDepthExactly) {
  FrameIntake intake;
  for (uint64_t s = 0; s < 3; ++s) {
    const codec::EncodedFrame e = encoded(s);
    auto frame = intake.admit(e, nullptr);
    ASSERT_TRUE(frame.ok()) << frame.error();
    auto reference = codec::decode_frame(e);
    ASSERT_TRUE(reference.ok());
    EXPECT_EQ(cv::norm(frame->depth, reference->depth, cv::NORM_INF), 0.0);
  }
  EXPECT_EQ(intake.accepted(), 3u);
  EXPECT_EQ(intake.rejected_total(), 0u);
  EXPECT_EQ(intake.missing(), 0u);
}

TEST(FrameIntake, RefusesABrokenMountingAndAnImpossibleAccelerometer) {
  FrameIntake intake;
  codec::EncodedFrame mounted = encoded(0);
  mounted.mounting_error = "mounting: pose quaternion is not unit length (norm 3)";
  FrameIntake::Rejection why;
  EXPECT_FALSE(intake.admit(mounted, &why).ok());
  EXPECT_EQ(why.reason, reject::kBadMounting);
  EXPECT_NE(why.detail.find("not unit length"), std::string::npos) << why.detail;
  codec::EncodedFrame shaken = encoded(1);
  shaken.specific_force_cam = Eigen::Vector3d(0.0, std::numeric_limits<double>::quiet_NaN(), 0.0);
  EXPECT_FALSE(intake.admit(shaken, &why).ok());
  EXPECT_EQ(why.reason, reject::kBadAccelerometer);
  codec::EncodedFrame good = encoded(2);
  good.specific_force_cam = Eigen::Vector3d(0.0, -9.8, 0.0);
  auto frame = intake.admit(good, nullptr);
  ASSERT_TRUE(frame.ok()) << frame.error();
  ASSERT_TRUE(frame->specific_force_cam.has_value());
  EXPECT_EQ(*frame->specific_force_cam, Eigen::Vector3d(0.0, -9.8, 0.0));
  EXPECT_EQ(intake.rejected().at(reject::kBadMounting), 1u);
  EXPECT_EQ(intake.rejected().at(reject::kBadAccelerometer), 1u);
  EXPECT_EQ(intake.accepted(), 1u);
}

TEST(FrameIntake, RefusesDuplicateAndOutOfOrderSequenceNumbers) {
  FrameIntake intake;
  ASSERT_TRUE(intake.admit(encoded(5), nullptr).ok());
  FrameIntake::Rejection why;
  EXPECT_FALSE(intake.admit(encoded(5), &why).ok());
  EXPECT_EQ(why.reason, reject::kDuplicateSeq);
  EXPECT_FALSE(intake.admit(encoded(3), &why).ok());
  EXPECT_EQ(why.reason, reject::kOutOfOrderSeq);
  ASSERT_TRUE(intake.admit(encoded(6), nullptr).ok());
  EXPECT_EQ(intake.rejected().at(reject::kDuplicateSeq), 1u);
  EXPECT_EQ(intake.rejected().at(reject::kOutOfOrderSeq), 1u);
  EXPECT_EQ(intake.accepted(), 2u);
}

TEST(FrameIntake, CountsSequenceGapsButNotRefusedFramesAsMissing) {
  FrameIntake intake;
  ASSERT_TRUE(intake.admit(encoded(0), nullptr).ok());
  codec::EncodedFrame corrupt = encoded(1);
  corrupt.color.resize(corrupt.color.size() / 3);
  EXPECT_FALSE(intake.admit(corrupt, nullptr).ok());
  ASSERT_TRUE(intake.admit(encoded(2), nullptr).ok());
  EXPECT_EQ(intake.missing(), 0u);  // frame 1 came, it was refused
  ASSERT_TRUE(intake.admit(encoded(6), nullptr).ok());
  EXPECT_EQ(intake.missing(), 3u);  // 3, 4, 5 never came
}

TEST(FrameIntake, FramesAnnouncedByTheEndOfStreamThatNeverCameAreMissing) {
  FrameIntake intake;
  ASSERT_TRUE(intake.admit(encoded(0), nullptr).ok());
  ASSERT_TRUE(intake.admit(encoded(1), nullptr).ok());
  // The last two of frames 0..3 were lost: no later frame shows the gap.
  intake.close_stream(3);
  EXPECT_EQ(intake.missing(), 2u);
  EXPECT_EQ(*intake.last_seq(), 3u);
  // Closing again, or with a sequence already seen, counts nothing more.
  intake.close_stream(3);
  intake.close_stream(1);
  EXPECT_EQ(intake.missing(), 2u);
}

codec::EncodedFrame in_stream(uint64_t seq, uint64_t stream_id) {
  codec::EncodedFrame e = encoded(seq);
  e.stream_id = stream_id;
  return e;
}

TEST(FrameIntake, ANewStreamStartsItsSequenceOverAndAStaleOneIsRefused) {
  FrameIntake intake;
  for (uint64_t s = 0; s < 5; ++s) ASSERT_TRUE(intake.admit(in_stream(s, 11), nullptr).ok());
  EXPECT_EQ(intake.streams(), 1u);
  // A restarted agent: new id, sequence numbers from 0 (or from its start
  // frame) again; neither out of order nor missing.
  ASSERT_TRUE(intake.admit(in_stream(0, 22), nullptr).ok());
  ASSERT_TRUE(intake.admit(in_stream(1, 22), nullptr).ok());
  EXPECT_EQ(intake.streams(), 2u);
  EXPECT_EQ(intake.stream_id(), 22u);
  EXPECT_EQ(*intake.last_seq(), 1u);
  EXPECT_EQ(intake.missing(), 0u);
  // A late frame of the replaced run.
  FrameIntake::Rejection why;
  EXPECT_FALSE(intake.admit(in_stream(5, 11), &why).ok());
  EXPECT_EQ(why.reason, reject::kStaleStream);
  EXPECT_EQ(intake.stream_id(), 22u);
  ASSERT_TRUE(intake.admit(in_stream(2, 22), nullptr).ok());
  // The camera is the map's: a new stream cannot change it.
  codec::EncodedFrame other = in_stream(0, 33);
  other.camera.fx = 60.0;
  EXPECT_FALSE(intake.admit(other, &why).ok());
  EXPECT_EQ(why.reason, reject::kCameraChanged);
  EXPECT_EQ(intake.accepted(), 8u);
}

TEST(FrameIntake, RefusesBadIntrinsicsChangedCameraAndCorruptImages) {
  FrameIntake intake;
  FrameIntake::Rejection why;
  codec::EncodedFrame nan = encoded(0);
  nan.camera.fx = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(intake.admit(nan, &why).ok());
  EXPECT_EQ(why.reason, reject::kBadIntrinsics);

  ASSERT_TRUE(intake.admit(encoded(1), nullptr).ok());
  codec::EncodedFrame other = encoded(2);
  other.camera.width = 128;  // the bytes are still 64x48
  EXPECT_FALSE(intake.admit(other, &why).ok());
  EXPECT_EQ(why.reason, reject::kCameraChanged);

  codec::EncodedFrame bad_color = encoded(3);
  for (size_t i = 200; i < bad_color.color.size(); ++i) bad_color.color[i] ^= 0x5A;
  bad_color.color.resize(300);
  EXPECT_FALSE(intake.admit(bad_color, &why).ok());
  EXPECT_EQ(why.reason, reject::kCorruptColor);

  codec::EncodedFrame bad_depth = encoded(4);
  bad_depth.depth.assign(bad_depth.depth.size(), 0xFF);
  EXPECT_FALSE(intake.admit(bad_depth, &why).ok());
  EXPECT_EQ(why.reason, reject::kCorruptDepth) << why.detail;

  EXPECT_EQ(intake.rejected_total(), 4u);
  EXPECT_EQ(intake.accepted(), 1u);
  EXPECT_TRUE(intake.admit(encoded(5), nullptr).ok());  // keeps going
}

}  // namespace
}  // namespace rgbd::slam

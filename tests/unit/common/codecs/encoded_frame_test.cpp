#include "common/codecs/encoded_frame.hpp"

#include <limits>

#include <gtest/gtest.h>

#include "common/sources/tum_folder_source.hpp"
#include "tests/test_data.hpp"

namespace rgbd::codec {
namespace {

RgbdFrame first_fr1_frame(CameraIntrinsics* camera) {
  auto source = TumFolderSource::open(test::data_path("rgbd_dataset_freiburg1_xyz"));
  EXPECT_TRUE(source.ok());
  *camera = (*source)->camera();
  return (*source)->next().frame;
}

TEST(EncodedFrame, RoundTripKeepsDepthExactAndMetadata) {
  RGBD_REQUIRE_DATA("rgbd_dataset_freiburg1_xyz/rgb.txt");
  CameraIntrinsics camera;
  const RgbdFrame frame = first_fr1_frame(&camera);
  for (DepthCodec depth_codec : {DepthCodec::kPng16, DepthCodec::kZstd, DepthCodec::kRvl}) {
    FrameEncoding encoding;
    encoding.depth_codec = depth_codec;
    auto encoded = encode_frame(frame, camera, encoding, "xtion0");
    ASSERT_TRUE(encoded.ok()) << encoded.error();
    EXPECT_EQ(encoded->camera_id, "xtion0");
    EXPECT_LT(encoded->color.size() + encoded->depth.size(), 400'000u);
    auto decoded = decode_frame(*encoded);
    ASSERT_TRUE(decoded.ok()) << decoded.error();
    EXPECT_EQ(decoded->sequence, frame.sequence);
    EXPECT_EQ(decoded->stamp_ns, frame.stamp_ns);
    EXPECT_EQ(decoded->depth_stamp_ns, frame.depth_stamp_ns);
    EXPECT_EQ(decoded->depth_units_per_metre, frame.depth_units_per_metre);
    EXPECT_EQ(cv::norm(decoded->depth, frame.depth, cv::NORM_INF), 0.0) << to_string(depth_codec);
    EXPECT_EQ(decoded->color.size(), frame.color.size());
  }
}

TEST(EncodedFrame, RejectsBadFramesFromTheWire) {
  RGBD_REQUIRE_DATA("rgbd_dataset_freiburg1_xyz/rgb.txt");
  CameraIntrinsics camera;
  const RgbdFrame frame = first_fr1_frame(&camera);
  auto good = encode_frame(frame, camera, FrameEncoding{}, "cam");
  ASSERT_TRUE(good.ok());

  EncodedFrame nan_intrinsics = *good;
  nan_intrinsics.camera.fx = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(decode_frame(nan_intrinsics).ok());

  EncodedFrame wrong_size = *good;
  wrong_size.camera.width = 320;
  EXPECT_FALSE(decode_frame(wrong_size).ok());

  EncodedFrame huge = *good;
  huge.camera.width = 100000;
  EXPECT_FALSE(decode_frame(huge).ok());

  EncodedFrame corrupt = *good;
  corrupt.depth.resize(corrupt.depth.size() / 2);
  auto bad = decode_frame(corrupt);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("depth"), std::string::npos) << bad.error();

  EncodedFrame no_color = *good;
  no_color.color.clear();
  EXPECT_FALSE(decode_frame(no_color).ok());

  CameraIntrinsics other = camera;
  other.width = 320;
  EXPECT_FALSE(encode_frame(frame, other, FrameEncoding{}, "cam").ok());
}

}  // namespace
}  // namespace rgbd::codec

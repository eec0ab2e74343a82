#include "map_server/core/keyframe_cloud.hpp"

#include <gtest/gtest.h>

#include "map_test_scene.hpp"

namespace rgbd::map {
namespace {

using test::desk_scene;

MapConfig::Sensor plain(int step) {
  MapConfig::Sensor s;
  s.pixel_step = step;
  s.min_range_m = 0.0;
  s.max_range_m = 20.0;
  s.undistort = false;
  return s;
}

TEST(KeyframeCloud, BackProjectsEverySampledPixelIntoTheCameraFrame) {
  const auto& scene = desk_scene();
  const RgbdFrame& frame = scene.frames[0];
  auto cloud = make_keyframe_cloud(scene.keyframes[0].frame, plain(1));
  ASSERT_TRUE(cloud.ok()) << cloud.error();
  EXPECT_EQ(cloud->points.size(), static_cast<size_t>(cv::countNonZero(frame.depth)));
  EXPECT_TRUE(cloud->colors.empty());
  // The first valid pixel, by the pinhole model at depth / units.
  for (int v = 0; v < frame.depth.rows; ++v)
    for (int u = 0; u < frame.depth.cols; ++u) {
      const uint16_t raw = frame.depth.at<uint16_t>(v, u);
      if (raw == 0) continue;
      const Eigen::Vector3d expected =
          scene.camera.backproject(u, v, raw / frame.depth_units_per_metre);
      EXPECT_LT((cloud->points[0].cast<double>() - expected).norm(), 1e-5);
      return;
    }
}

TEST(KeyframeCloud, SubsamplesAndFiltersByRange) {
  const auto& scene = desk_scene();
  auto full = make_keyframe_cloud(scene.frames[0], scene.camera, plain(1));
  auto quarter = make_keyframe_cloud(scene.frames[0], scene.camera, plain(2));
  ASSERT_TRUE(full.ok() && quarter.ok());
  const double ratio = static_cast<double>(quarter->points.size()) / full->points.size();
  EXPECT_NEAR(ratio, 0.25, 0.02);

  MapConfig::Sensor ranged = plain(2);
  ranged.min_range_m = 1.0;
  ranged.max_range_m = 2.0;
  ranged.clear_beyond_max_range = false;
  auto near = make_keyframe_cloud(scene.frames[0], scene.camera, ranged);
  ASSERT_TRUE(near.ok());
  ASSERT_FALSE(near->points.empty());
  EXPECT_EQ(near->beyond_max_range, 0u);
  for (const auto& p : near->points) {
    EXPECT_GE(p.norm(), 1.0f - 1e-6f);
    EXPECT_LE(p.norm(), 2.0f + 1e-6f);
  }
  // Kept to clear free space, points past max range are counted.
  ranged.clear_beyond_max_range = true;
  auto clearing = make_keyframe_cloud(scene.frames[0], scene.camera, ranged);
  ASSERT_TRUE(clearing.ok());
  EXPECT_GT(clearing->beyond_max_range, 0u);
  EXPECT_EQ(clearing->points.size(), near->points.size() + clearing->beyond_max_range);
}

TEST(KeyframeCloud, RespectsDepthUnitsAndKeepsColours) {
  const auto& scene = desk_scene();
  const RgbdFrame& tum = scene.frames[0];  // 5000 units per metre
  // The same geometry in millimetres (OpenNI's unit), through the codec.
  RgbdFrame mm = tum;
  mm.depth = cv::Mat();  // a copy's Mat shares the scene's pixels: write new ones
  tum.depth.convertTo(mm.depth, CV_16U, 1000.0 / 5000.0);
  mm.depth_units_per_metre = 1000.0;
  auto encoded = codec::encode_frame(mm, scene.camera, codec::FrameEncoding{}, "mm");
  ASSERT_TRUE(encoded.ok()) << encoded.error();
  EXPECT_EQ(encoded->camera.depth_units_per_metre, 1000.0);

  MapConfig::Sensor options = plain(4);
  options.color = true;
  auto a = make_keyframe_cloud(tum, scene.camera, options);
  auto b = make_keyframe_cloud(*encoded, options);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->points.size(), b->points.size());
  for (size_t i = 0; i < a->points.size(); i += 97)
    EXPECT_LT((a->points[i] - b->points[i]).norm(), 1e-3f * a->points[i].norm() + 1e-3f);

  ASSERT_EQ(a->colors.size(), a->points.size());
  // Colours are RGB of the sampled pixel (the frame is BGR).
  const Eigen::Vector3f& p = a->points[0];
  const int u = static_cast<int>(std::lround(scene.camera.fx * p.x() / p.z() + scene.camera.cx));
  const int v = static_cast<int>(std::lround(scene.camera.fy * p.y() / p.z() + scene.camera.cy));
  const cv::Vec3b bgr = tum.color.at<cv::Vec3b>(v, u);
  EXPECT_EQ(a->colors[0][0], bgr[2]);
  EXPECT_EQ(a->colors[0][1], bgr[1]);
  EXPECT_EQ(a->colors[0][2], bgr[0]);
}

TEST(KeyframeCloud, UndistortsThroughTheCameraModel) {
  auto camera = camera_preset("freiburg1");
  ASSERT_TRUE(camera.ok());
  RgbdFrame flat;
  flat.depth = cv::Mat(camera->height, camera->width, CV_16UC1, cv::Scalar(10000));  // 2 m
  flat.depth_units_per_metre = 5000.0;
  MapConfig::Sensor options = plain(1);
  auto raw = make_keyframe_cloud(flat, *camera, options);
  options.undistort = true;
  auto undistorted = make_keyframe_cloud(flat, *camera, options);
  ASSERT_TRUE(raw.ok() && undistorted.ok());
  ASSERT_EQ(raw->points.size(), static_cast<size_t>(camera->width * camera->height));
  ASSERT_EQ(undistorted->points.size(), raw->points.size());
  const size_t centre = static_cast<size_t>(255 * camera->width + 318);
  const size_t corner = 0;
  EXPECT_LT((raw->points[centre] - undistorted->points[centre]).norm(), 1e-3f);
  // fr1's radial distortion moves the corner ray by several centimetres at 2 m.
  EXPECT_GT((raw->points[corner] - undistorted->points[corner]).norm(), 0.02f);
  EXPECT_FLOAT_EQ(undistorted->points[corner].z(), 2.0f);
}

TEST(KeyframeCloud, RejectsBadFramesWithTheReason) {
  const auto& scene = desk_scene();
  codec::EncodedFrame truncated = scene.keyframes[0].frame;
  truncated.depth.resize(truncated.depth.size() / 2);
  auto a = make_keyframe_cloud(truncated, plain(2));
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().find("depth"), std::string::npos) << a.error();

  codec::EncodedFrame bad_camera = scene.keyframes[0].frame;
  bad_camera.camera.fx = 0.0;
  EXPECT_FALSE(make_keyframe_cloud(bad_camera, plain(2)).ok());
  bad_camera = scene.keyframes[0].frame;
  bad_camera.camera.depth_units_per_metre = std::nan("");
  EXPECT_FALSE(make_keyframe_cloud(bad_camera, plain(2)).ok());

  RgbdFrame small = scene.frames[0];
  small.depth = cv::Mat(10, 10, CV_16UC1, cv::Scalar(5000));
  auto b = make_keyframe_cloud(small, scene.camera, plain(2));
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("depth"), std::string::npos) << b.error();

  RgbdFrame no_colour = scene.frames[0];
  no_colour.color = cv::Mat();
  MapConfig::Sensor with_colour = plain(2);
  with_colour.color = true;
  EXPECT_FALSE(make_keyframe_cloud(no_colour, scene.camera, with_colour).ok());
  EXPECT_TRUE(make_keyframe_cloud(no_colour, scene.camera, plain(2)).ok());
}

}  // namespace
}  // namespace rgbd::map

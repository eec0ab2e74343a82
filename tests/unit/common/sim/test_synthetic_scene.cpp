#include "common/sim/camera_path.hpp"
#include "common/sim/sensor_effects.hpp"
#include "common/sim/synthetic_scene.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace rgbd {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

CameraIntrinsics synthetic_camera() {
  return *camera_preset("synthetic");
}

// A room big enough that only its floor (z = 0) is in view of a camera
// looking down from 1.5 m.
SyntheticScene floor_scene() {
  SyntheticScene scene;
  TexturedBox room;
  room.T_world_box.translation() = Eigen::Vector3d(0, 0, 5);
  room.half_extents_m = Eigen::Vector3d(10, 10, 5);
  room.inside = true;
  room.texel_m = 0.02;
  scene.add_box(room, 7);
  return scene;
}

TEST(SyntheticScene, DepthOfATiltedPlaneIsExactZDepth) {
  const SyntheticScene scene = floor_scene();
  const CameraIntrinsics camera = synthetic_camera();
  // Looking straight down (camera z = world -z), then tilted 20 deg about x.
  Pose T_world_cam = Pose::Identity();
  Eigen::Matrix3d down;
  down << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T_world_cam.linear() = down * Eigen::AngleAxisd(20 * kDeg, Eigen::Vector3d::UnitX()).matrix();
  T_world_cam.translation() = Eigen::Vector3d(0.3, -0.2, 1.5);
  auto images = scene.render(camera, T_world_cam);
  ASSERT_TRUE(images.ok()) << images.error();
  ASSERT_EQ(images->depth.type(), CV_16UC1);
  ASSERT_EQ(images->color.type(), CV_8UC3);
  int exact = 0, total = 0;
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector3d d_world =
          T_world_cam.linear() *
          Eigen::Vector3d((u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0);
      // Ray o + t d with d_cam.z = 1 reaches the floor at t = z-depth.
      const double z = -T_world_cam.translation().z() / d_world.z();
      const int expected = static_cast<int>(std::lround(z * camera.depth_units_per_metre));
      const int got = images->depth.at<uint16_t>(v, u);
      ASSERT_LE(std::abs(got - expected), 1) << "pixel " << u << "," << v;
      exact += got == expected;
      ++total;
    }
  }
  EXPECT_GE(exact, total * 999 / 1000);
}

TEST(SyntheticScene, FrontoParallelPlaneHasConstantDepth) {
  const SyntheticScene scene = floor_scene();
  Pose T_world_cam = Pose::Identity();
  Eigen::Matrix3d down;
  down << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T_world_cam.linear() = down;
  T_world_cam.translation() = Eigen::Vector3d(0, 0, 1.2346);
  auto images = scene.render(synthetic_camera(), T_world_cam);
  ASSERT_TRUE(images.ok());
  double min_v, max_v;
  cv::minMaxLoc(images->depth, &min_v, &max_v);
  EXPECT_EQ(min_v, 6173.0);  // 1.2346 m * 5000
  EXPECT_EQ(max_v, 6173.0);
}

TEST(SyntheticScene, SolidBoxOccludesTheRoomAtItsExactDepth) {
  SyntheticScene scene = floor_scene();
  TexturedBox box;
  box.T_world_box.translation() = Eigen::Vector3d(0, 0, 0.25);
  box.half_extents_m = Eigen::Vector3d(0.2, 0.2, 0.25);
  scene.add_box(box, 3);
  Pose T_world_cam = Pose::Identity();
  Eigen::Matrix3d down;
  down << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  T_world_cam.linear() = down;
  T_world_cam.translation() = Eigen::Vector3d(0, 0, 1.5);
  const CameraIntrinsics camera = synthetic_camera();
  auto images = scene.render(camera, T_world_cam);
  ASSERT_TRUE(images.ok());
  // Box top at z = 0.5 (1.0 m away), the floor beyond it at 1.5 m.
  EXPECT_EQ(images->depth.at<uint16_t>(240, 320), 5000);
  EXPECT_EQ(images->depth.at<uint16_t>(10, 10), 7500);
}

TEST(SyntheticScene, RejectsInvalidIntrinsics) {
  CameraIntrinsics camera = synthetic_camera();
  camera.width = 0;
  EXPECT_FALSE(floor_scene().render(camera, Pose::Identity()).ok());
}

TEST(SyntheticScene, StandardRoomTexturesStaySmall) {
  const SyntheticScene room = SyntheticScene::make_room(1);
  EXPECT_GE(room.boxes().size(), 10u);
  EXPECT_LT(room.texture_bytes(), 8u * 1024 * 1024);
}

TEST(SyntheticScene, RendersWithLensDistortion) {
  const SyntheticScene room = SyntheticScene::make_room(1);
  auto path = CameraPath::make("desk", 1);
  ASSERT_TRUE(path.ok());
  auto images = room.render(*camera_preset("freiburg1"), path->pose_at(0.0));
  ASSERT_TRUE(images.ok()) << images.error();
  EXPECT_GT(cv::countNonZero(images->depth), 0.95 * images->depth.total());
}

TEST(SyntheticScene, ProceduralTextureIsDeterministicAndSeeded) {
  const cv::Mat a = make_procedural_texture(128, 96, 5);
  const cv::Mat b = make_procedural_texture(128, 96, 5);
  const cv::Mat c = make_procedural_texture(128, 96, 6);
  ASSERT_EQ(a.size(), cv::Size(128, 96));
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1), 0.0);
}

TEST(SyntheticScene, DepthNoiseFollowsSigmaTimesZSquared) {
  // A constant-depth image per band: 1 m, 2 m, 3 m.
  for (double z : {1.0, 2.0, 3.0}) {
    cv::Mat depth(200, 300, CV_16UC1, cv::Scalar(z * 5000));
    add_depth_noise(depth, 5000.0, 0.002, 42);
    double sum = 0, sum2 = 0;
    for (int v = 0; v < depth.rows; ++v)
      for (int u = 0; u < depth.cols; ++u) {
        const double e = depth.at<uint16_t>(v, u) / 5000.0 - z;
        sum += e, sum2 += e * e;
      }
    const double n = static_cast<double>(depth.total());
    const double sigma = std::sqrt(sum2 / n - (sum / n) * (sum / n));
    EXPECT_NEAR(sigma, 0.002 * z * z, 0.05 * 0.002 * z * z) << "z = " << z;
    EXPECT_NEAR(sum / n, 0.0, 0.001 * z * z);
  }
  cv::Mat zero(10, 10, CV_16UC1, cv::Scalar(0));
  add_depth_noise(zero, 5000.0, 0.01, 1);
  EXPECT_EQ(cv::countNonZero(zero), 0);  // no measurement stays none
}

}  // namespace
}  // namespace rgbd

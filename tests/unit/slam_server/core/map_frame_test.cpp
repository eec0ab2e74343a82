// The map frame stage: up from a level-on-average base or an accelerometer,
// the base's ground point as origin, and the refusal of an accelerometer
// that contradicts the mounting.
#include "slam_server/core/map_frame.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace rgbd::slam {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int64_t kFrameNs = 33'333'333;

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

// A base walking ahead in a gravity frame G (z up), its trunk pitching and
// rolling about level; the camera on it as the description says.
Pose walking_camera_in_gravity(const RobotDescription& robot, double t_s) {
  const double pitch = 1.5 * kDeg * std::sin(2.0 * M_PI * 1.5 * t_s);
  const double roll = 1.2 * kDeg * std::cos(2.0 * M_PI * 0.75 * t_s);
  Pose T_G_base = Pose::Identity();
  T_G_base.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                       Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                       Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                          .toRotationMatrix();
  T_G_base.translation() = Eigen::Vector3d(1.0 + 0.15 * t_s, 2.0, 0.0);
  return T_G_base * robot.T_base_camera;
}

TEST(MapFrame, ALevelBaseAtTheStartIsTheMountingItself) {
  const RobotDescription robot = walking_robot_description(0.40, 20.0);
  MapFrame frame(robot);
  ASSERT_TRUE(frame.observe(0, Pose::Identity(), std::nullopt).ok());
  EXPECT_TRUE(frame.gravity_aligned());
  EXPECT_STREQ(frame.gravity_source(), "mounting");
  EXPECT_TRUE(frame.T_map_world().isApprox(robot.T_base_camera, 1e-12));
  const Pose camera = frame.T_map_camera(Pose::Identity());
  EXPECT_NEAR((camera.translation() - Eigen::Vector3d(0, 0, 0.40)).norm(), 0.0, 1e-12);
  EXPECT_TRUE(frame.T_map_base(Pose::Identity()).isApprox(Pose::Identity(), 1e-12));
}

TEST(MapFrame, UpIsTheAverageOfAWalkingBaseThatIsLevelOnlyOnAverage) {
  const RobotDescription robot = walking_robot_description(0.40, 20.0);
  MapFrame frame(robot);
  const Pose T_G_cam0 = walking_camera_in_gravity(robot, 0.0);
  // At the start the trunk rolls 1.2 deg: the start alone would be that far off.
  const Eigen::Vector3d start_up_G = (T_G_cam0 * robot.T_base_camera.inverse()).linear().col(2);
  EXPECT_NEAR(angle_deg(start_up_G, Eigen::Vector3d::UnitZ()), 1.2, 0.01);
  uint64_t versions = 0;
  for (int k = 0; k < 150; ++k) {  // 5 s: settles after 3
    const double t = k * kFrameNs * 1e-9;
    const Pose T_world_cam = T_G_cam0.inverse() * walking_camera_in_gravity(robot, t);
    ASSERT_TRUE(frame.observe(k * kFrameNs, T_world_cam, std::nullopt).ok());
    if (k == 100) versions = frame.version();
  }
  EXPECT_TRUE(frame.settled());
  EXPECT_EQ(frame.version(), versions) << "frozen after the settle time";
  // The map's up, seen in G: 2.25 roll cycles in 3 s leave 1.2 / (2 pi 2.25)
  // = 0.085 deg of the roll, and a little of the pitch.
  const Pose T_G_map = T_G_cam0 * frame.T_map_world().inverse();
  EXPECT_LT(angle_deg(T_G_map.linear().col(2), Eigen::Vector3d::UnitZ()), 0.2);
  // Origin on the ground under the start, heading along the base's.
  EXPECT_NEAR(T_G_map.translation().z(), 0.0, 0.002);
  EXPECT_NEAR((T_G_map.translation().head<2>() - Eigen::Vector2d(1.0, 2.0)).norm(), 0.0, 0.01);
  EXPECT_LT(angle_deg(T_G_map.linear().col(0), Eigen::Vector3d(std::cos(0.3), std::sin(0.3), 0.0)),
            0.2);
  // The camera's height in the map: the mounting's, to the trunk's sway.
  const Pose later = T_G_cam0.inverse() * walking_camera_in_gravity(robot, 2.0);
  EXPECT_NEAR(frame.T_map_camera(later).translation().z(), 0.40, 0.003);
}

TEST(MapFrame, AnAccelerometerGivesUpToAHandHeldCamera) {
  RobotDescription robot;  // hand-held: identity, no gravity from the mounting
  MapFrame none(robot);
  ASSERT_TRUE(none.observe(0, Pose::Identity(), std::nullopt).ok());
  EXPECT_FALSE(none.gravity_aligned());
  EXPECT_TRUE(none.T_map_world().isApprox(Pose::Identity()));

  MapFrame frame(robot);
  Pose T_G_cam0 = Pose::Identity();
  T_G_cam0.linear() = (Eigen::AngleAxisd(-115.0 * kDeg, Eigen::Vector3d::UnitX()) *
                       Eigen::AngleAxisd(8.0 * kDeg, Eigen::Vector3d::UnitZ()))
                          .toRotationMatrix();
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0.0, 0.3);  // m/s^2
  for (int k = 0; k < 60; ++k) {
    Pose T_G_cam = T_G_cam0;
    T_G_cam.linear() = T_G_cam0.linear() *
                       Eigen::AngleAxisd(0.01 * k, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::Vector3d f = T_G_cam.linear().transpose() * Eigen::Vector3d(0, 0, 9.81) +
                              Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    ASSERT_TRUE(frame.observe(k * kFrameNs, T_G_cam0.inverse() * T_G_cam, f).ok());
  }
  EXPECT_TRUE(frame.gravity_aligned());
  EXPECT_STREQ(frame.gravity_source(), "accelerometer");
  const Pose T_G_map = T_G_cam0 * frame.T_map_world().inverse();
  EXPECT_LT(angle_deg(T_G_map.linear().col(2), Eigen::Vector3d::UnitZ()), 0.5);
}

TEST(MapFrame, RefusesAnAccelerometerThatContradictsTheMounting) {
  const RobotDescription robot = walking_robot_description(0.40, 20.0);
  MapFrame frame(robot);
  // The camera is really tilted 35 deg down, not 20: its accelerometer says so.
  const RobotDescription real = walking_robot_description(0.40, 35.0);
  const Eigen::Vector3d f = real.T_base_camera.linear().transpose() * Eigen::Vector3d(0, 0, 9.81);
  const Status refused = frame.observe(0, Pose::Identity(), f);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("15 deg from the mounting's"), std::string::npos)
      << refused.error();
  EXPECT_TRUE(frame.T_map_world().isApprox(robot.T_base_camera, 1e-12)) << "left as it was";
  // Within the allowed angle it is taken, and it wins over the mounting.
  const RobotDescription close = walking_robot_description(0.40, 23.0);
  const Eigen::Vector3d g = close.T_base_camera.linear().transpose() * Eigen::Vector3d(0, 0, 9.81);
  MapFrame taken(robot);
  ASSERT_TRUE(taken.observe(0, Pose::Identity(), g).ok());
  EXPECT_NEAR(taken.disagreement_deg(), 3.0, 1e-6);
  EXPECT_STREQ(taken.gravity_source(), "accelerometer");
}

}  // namespace
}  // namespace rgbd::slam

// The robot description: the shipped files, exact round trips through YAML,
// and the refusal of mountings that are not rotations.
#include "common/robot_description.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

namespace rgbd {
namespace {

const std::string kRobots = std::string(RGBD_SOURCE_DIR) + "/deploy/config/robots/";

TEST(RobotDescription, TheShippedWalkingRobotIsTheSimulatorsMounting) {
  auto messor = RobotDescription::load(kRobots + "messor2.yaml");
  ASSERT_TRUE(messor.ok()) << messor.error();
  const RobotDescription expected = walking_robot_description(0.40, 20.0);
  EXPECT_TRUE(messor->T_base_camera.isApprox(expected.T_base_camera, 1e-8));
  EXPECT_TRUE(messor->gravity_from_mounting);
  EXPECT_EQ(messor->map_frame, "map");
  // The optical axis points ahead and 20 deg down.
  const Eigen::Vector3d ahead = messor->T_base_camera.linear().col(2);
  EXPECT_NEAR(std::asin(-ahead.z()) * 180.0 / M_PI, 20.0, 1e-6);
  EXPECT_NEAR(ahead.x(), std::cos(20.0 * M_PI / 180.0), 1e-8);

  auto handheld = RobotDescription::load(kRobots + "handheld.yaml");
  ASSERT_TRUE(handheld.ok()) << handheld.error();
  EXPECT_TRUE(handheld->T_base_camera.isApprox(Pose::Identity()));
  EXPECT_FALSE(handheld->gravity_from_mounting);
}

TEST(RobotDescription, RoundTripsThroughYamlExactly) {
  RobotDescription d = walking_robot_description(0.37, 13.0);
  d.name = "probe";
  d.base_frame = "base_link";
  d.gravity_settle_s = 2.5;
  d.max_gravity_disagreement_deg = 7.0;
  auto back = RobotDescription::from_yaml(YAML::Load(d.to_yaml()));
  ASSERT_TRUE(back.ok()) << back.error() << "\n" << d.to_yaml();
  EXPECT_EQ(back->name, "probe");
  EXPECT_EQ(back->base_frame, "base_link");
  EXPECT_TRUE(back->T_base_camera.isApprox(d.T_base_camera, 1e-9));
  EXPECT_EQ(back->gravity_settle_s, 2.5);
  EXPECT_EQ(back->max_gravity_disagreement_deg, 7.0);
  EXPECT_TRUE(back->gravity_from_mounting);
}

TEST(RobotDescription, RefusesAMountingThatIsNotARotation) {
  const char* scaled = "mounting:\n  rotation: [[1.1, 0, 0], [0, 1, 0], [0, 0, 1]]\n";
  auto a = RobotDescription::from_yaml(YAML::Load(scaled));
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().find("mounting.rotation: not a rotation"), std::string::npos) << a.error();
  const char* mirrored = "mounting:\n  rotation: [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]\n";
  auto b = RobotDescription::from_yaml(YAML::Load(mirrored));
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().find("determinant -1"), std::string::npos) << b.error();
  const char* short_row = "mounting:\n  rotation: [[1, 0], [0, 1, 0], [0, 0, 1]]\n";
  auto c = RobotDescription::from_yaml(YAML::Load(short_row));
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("three rows of three numbers"), std::string::npos) << c.error();
  const char* bad_keys =
      "mounting:\n  translation_m: [0, 0]\ngravity:\n  settle_s: -1\nwheels: 4\n";
  auto d = RobotDescription::from_yaml(YAML::Load(bad_keys));
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.error().find("mounting.translation_m"), std::string::npos) << d.error();
  EXPECT_NE(d.error().find("gravity.settle_s"), std::string::npos) << d.error();
  EXPECT_NE(d.error().find("wheels: unknown key"), std::string::npos) << d.error();
}

TEST(RobotDescription, IsFoundInADatasetFolderOnlyWhenThere) {
  const auto folder = std::filesystem::temp_directory_path() / "rgbd_robot_description_test";
  std::filesystem::remove_all(folder);
  std::filesystem::create_directories(folder);
  auto none = find_robot_description(folder.string());
  ASSERT_TRUE(none.ok()) << none.error();
  EXPECT_FALSE(none->has_value());
  std::ofstream(folder / kRobotDescriptionFile) << walking_robot_description(0.4, 20).to_yaml();
  auto found = find_robot_description(folder.string());
  ASSERT_TRUE(found.ok()) << found.error();
  ASSERT_TRUE(found->has_value());
  EXPECT_EQ((*found)->name, "messor2");
  std::ofstream(folder / kRobotDescriptionFile)
      << "mounting: {rotation: [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}\n";
  auto bad = find_robot_description(folder.string());
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("robot.yaml"), std::string::npos) << bad.error();
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace rgbd

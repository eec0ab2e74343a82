// The offline slam_server executable: clear failures on bad input, broken
// frames skipped and counted.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "tests/process_util.hpp"

#include "common/tum_io.hpp"
#include "tests/test_data.hpp"

namespace fs = std::filesystem;

namespace {

using rgbd::test::CommandResult;

CommandResult run_command(const std::string& arguments) {
  return rgbd::test::run_command(std::string(RGBD_BIN_DIR) + "/slam_server", arguments);
}

// A small TUM folder: the first `frames` colour frames of the fr1 window and
// the depth frames near them.
fs::path make_small_dataset(const fs::path& dir, int frames) {
  const fs::path source = rgbd::test::data_path("rgbd_dataset_freiburg1_xyz");
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  auto colors = rgbd::read_file_list((source / "rgb.txt").string());
  auto depths = rgbd::read_file_list((source / "depth.txt").string());
  std::ofstream rgb(dir / "rgb.txt"), depth(dir / "depth.txt");
  int64_t last_stamp = 0;
  for (int i = 0; i < frames; ++i) {
    const auto& c = (*colors)[i];
    fs::copy_file(source / c.path, dir / c.path);
    rgb << rgbd::format_stamp(c.stamp_ns) << " " << c.path << "\n";
    last_stamp = c.stamp_ns;
  }
  for (const auto& d : *depths) {
    if (d.stamp_ns > last_stamp + 20'000'000) break;
    fs::copy_file(source / d.path, dir / d.path);
    depth << rgbd::format_stamp(d.stamp_ns) << " " << d.path << "\n";
  }
  return dir;
}

TEST(SlamServerCli, HelpExitsZero) {
  const CommandResult run = run_command("--help");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.output.find("--dataset"), std::string::npos);
}

TEST(SlamServerCli, MissingDatasetIsAClearError) {
  const CommandResult run =
      run_command("--dataset /nonexistent/folder --trajectory /tmp/never.txt");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("'/nonexistent/folder' not found"), std::string::npos) << run.output;
}

TEST(SlamServerCli, BadConfigIsAClearError) {
  const fs::path config = fs::temp_directory_path() / "slam_server_cli_bad.yaml";
  std::ofstream(config) << "tracker: {orb_features: 5}\nbogus: 1\n";
  const CommandResult run = run_command("--config " + config.string() + " --max-frames 1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("tracker.orb_features"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("bogus: unknown key"), std::string::npos) << run.output;
  fs::remove(config);
}

TEST(SlamServerCli, BrokenFrameIsSkippedAndCounted) {
  RGBD_REQUIRE_DATA("rgbd_dataset_freiburg1_xyz/rgb.txt");
  const fs::path dir = fs::temp_directory_path() / ("slam_cli_data_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  make_small_dataset(dir, 12);
  auto colors = rgbd::read_file_list((dir / "rgb.txt").string());
  std::ofstream(dir / (*colors)[5].path, std::ios::trunc) << "not a png";

  const fs::path trajectory = dir / "trajectory.txt";
  const CommandResult run =
      run_command("--dataset " + dir.string() + " --trajectory " + trajectory.string());
  EXPECT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("bad, skipped: 1"), std::string::npos) << run.output;
  auto poses = rgbd::read_trajectory(trajectory.string());
  ASSERT_TRUE(poses.ok()) << poses.error();
  EXPECT_EQ(poses->size(), 11u);
  fs::remove_all(dir);
}

// The description in the dataset folder places the map; --robot overrides
// it; a bad one, or an accelerometer that contradicts it, is refused.
TEST(SlamServerCli, TheDatasetsRobotDescriptionGivesTheMapFrame) {
  RGBD_REQUIRE_DATA("rgbd_dataset_freiburg1_xyz/rgb.txt");
  const fs::path dir = fs::temp_directory_path() / ("slam_cli_robot_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  make_small_dataset(dir, 6);
  const std::string robots = std::string(RGBD_SOURCE_DIR) + "/deploy/config/robots/";
  fs::copy_file(robots + "messor2.yaml", dir / "robot.yaml");
  const fs::path trajectory = dir / "trajectory.txt";
  const std::string args = "--dataset " + dir.string() + " --trajectory " + trajectory.string();

  CommandResult run = run_command(args);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("robot: 'messor2' from the dataset's robot.yaml"), std::string::npos)
      << run.output;
  auto poses = rgbd::read_trajectory(trajectory.string());
  ASSERT_TRUE(poses.ok() && !poses->empty());
  // The first camera, before up has averaged over any motion: the mounting.
  EXPECT_NEAR(poses->front().T_world_cam.translation().z(), 0.40, 0.01);

  run = run_command(args + " --robot " + robots + "handheld.yaml");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  poses = rgbd::read_trajectory(trajectory.string());
  ASSERT_TRUE(poses.ok() && !poses->empty());
  EXPECT_TRUE(poses->front().T_world_cam.isApprox(rgbd::Pose::Identity(), 1e-9));

  // The Kinect's accelerometer says up is ahead of the camera: 110 deg from
  // where the mounting puts it.
  std::ofstream accelerometer(dir / "accelerometer.txt");
  auto colors = rgbd::read_file_list((dir / "rgb.txt").string());
  for (const auto& c : *colors) accelerometer << rgbd::format_stamp(c.stamp_ns) << " 0 0 9.8\n";
  accelerometer.close();
  run = run_command(args);
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("deg from the mounting's (robot 'messor2' allows 10 deg)"),
            std::string::npos)
      << run.output;

  std::ofstream(dir / "robot.yaml", std::ios::trunc)
      << "mounting: {rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}\n";
  run = run_command(args);
  EXPECT_EQ(run.exit_code, 2) << run.output;
  EXPECT_NE(run.output.find("mounting.rotation: not a rotation"), std::string::npos) << run.output;
  fs::remove_all(dir);
}

}  // namespace

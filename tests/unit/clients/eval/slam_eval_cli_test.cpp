// Runs the built slam_eval binary: exit codes and messages for bad input,
// and the printed numbers for a reference case.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "tests/test_data.hpp"

namespace {

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

RunResult run_slam_eval(const std::string& arguments) {
  const std::string command = std::string(RGBD_BIN_DIR) + "/slam_eval " + arguments + " 2>&1";
  RunResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  return result;
}

std::string write_temp_file(const std::string& name, const std::string& content) {
  const std::string path = ::testing::TempDir() + "/slam_eval_cli_" + name;
  std::ofstream(path) << content;
  return path;
}

std::string quoted(const std::string& path) {
  return "'" + path + "'";
}

const char* const kTwoPoses =
    "# timestamp tx ty tz qx qy qz qw\n"
    "100.000000 0 0 0 0 0 0 1\n"
    "100.100000 1 0 0 0 0 0 1\n"
    "100.200000 2 0 0 0 0 0 1\n";

TEST(SlamEvalCli, HelpSucceeds) {
  const RunResult r = run_slam_eval("--help");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("--groundtruth"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--max-dt"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--plots"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("--frame-stats"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("map_matches.svg"), std::string::npos) << r.output;
}

TEST(SlamEvalCli, MissingArgumentsFail) {
  const RunResult r = run_slam_eval("");
  EXPECT_NE(r.exit_code, 0) << r.output;
}

TEST(SlamEvalCli, MissingFileFailsWithItsName) {
  const std::string good = write_temp_file("good.txt", kTwoPoses);
  const std::string missing = ::testing::TempDir() + "/slam_eval_cli_does_not_exist.txt";
  RunResult r = run_slam_eval("--groundtruth " + quoted(missing) + " --estimate " + quoted(good));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("does_not_exist"), std::string::npos) << r.output;
  r = run_slam_eval("--groundtruth " + quoted(good) + " --estimate " + quoted(missing));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("does_not_exist"), std::string::npos) << r.output;
}

TEST(SlamEvalCli, MalformedFileFailsWithTheLine) {
  const std::string good = write_temp_file("good2.txt", kTwoPoses);
  const std::string bad = write_temp_file("bad.txt", "100.0 0 0 0 0 0 0 1\n100.1 0 0 zero\n");
  const RunResult r = run_slam_eval("-g " + quoted(good) + " -e " + quoted(bad));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(":2:"), std::string::npos) << r.output;
}

TEST(SlamEvalCli, EmptyFileFails) {
  const std::string good = write_temp_file("good3.txt", kTwoPoses);
  const std::string empty = write_temp_file("empty.txt", "# nothing here\n");
  const RunResult r = run_slam_eval("-g " + quoted(good) + " -e " + quoted(empty));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("no poses"), std::string::npos) << r.output;
}

TEST(SlamEvalCli, NoAssociationFails) {
  const std::string gt = write_temp_file("gt4.txt", kTwoPoses);
  const std::string late = write_temp_file("late.txt",
                                           "500.000000 0 0 0 0 0 0 1\n"
                                           "500.100000 1 0 0 0 0 0 1\n");
  const RunResult r = run_slam_eval("-g " + quoted(gt) + " -e " + quoted(late));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("0 pose pair"), std::string::npos) << r.output;
}

TEST(SlamEvalCli, RejectsANonPositiveMaxDt) {
  const std::string gt = write_temp_file("gt5.txt", kTwoPoses);
  const RunResult r = run_slam_eval("-g " + quoted(gt) + " -e " + quoted(gt) + " --max-dt -1");
  EXPECT_NE(r.exit_code, 0) << r.output;
}

TEST(SlamEvalCli, PrintsTheReferenceNumbersAndWritesJson) {
  const std::string gt_rel = "rgbd_dataset_freiburg1_xyz/groundtruth.txt";
  const std::string est_rel = "reference_trajectories/freiburg1_xyz-rgbdslam_window200.txt";
  RGBD_REQUIRE_DATA(gt_rel);
  RGBD_REQUIRE_DATA(est_rel);
  const std::string json = ::testing::TempDir() + "/slam_eval_cli_window.json";
  std::remove(json.c_str());
  const RunResult r =
      run_slam_eval("--groundtruth " + quoted(rgbd::test::data_path(gt_rel)) + " --estimate " +
                    quoted(rgbd::test::data_path(est_rel)) + " --json " + quoted(json));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* expected : {"192 pairs", "0.0136435", "190 pairs", "0.0062172", "0.3602573",
                               "162 pairs", "0.0215791", "0.7800029", "13.643"})
    EXPECT_NE(r.output.find(expected), std::string::npos) << expected << "\n" << r.output;
  std::ifstream in(json);
  ASSERT_TRUE(in.good()) << json;
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"pairs\": 192"), std::string::npos) << text;
  EXPECT_NE(text.find("\"rmse_m\": 0.01364"), std::string::npos) << text;
}

const char* const kFrameStatsHeader =
    "seq,stamp_s,status,tracks,vo_inliers,map_matches,guided_matches,keyframe\n";

TEST(SlamEvalCli, WritesPlotsWithFrameStats) {
  // Enough poses for RPE per frame (pairs with the last pose are dropped).
  const std::string gt = write_temp_file("gt6.txt",
                                         "100.000000 0 0 0 0 0 0 1\n"
                                         "100.100000 1 0 0 0 0 0 1\n"
                                         "100.200000 2 0 0 0 0 0 1\n"
                                         "100.300000 3 0.1 0 0 0 0 1\n"
                                         "100.400000 4 0.3 0 0 0 0 1\n");
  const std::string stats =
      write_temp_file("stats6.csv", std::string(kFrameStatsHeader) +
                                        "0,100.000000,initialized,0,0,0,0,1\n"
                                        "1,100.100000,tracking,300,250,120,0,0\n"
                                        "2,100.200000,tracking,290,240,118,3,1\n");
  const std::string dir = ::testing::TempDir() + "/slam_eval_cli_plots6";
  std::filesystem::remove_all(dir);
  const RunResult r = run_slam_eval("-g " + quoted(gt) + " -e " + quoted(gt) + " --plots " +
                                    quoted(dir) + " --frame-stats " + quoted(stats));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("warning"), std::string::npos) << r.output;
  for (const char* name : {"trajectory.svg", "ate.svg", "rpe.svg", "map_matches.svg"})
    EXPECT_TRUE(std::filesystem::is_regular_file(dir + "/" + name)) << name << "\n" << r.output;
}

TEST(SlamEvalCli, BadFrameStatsFailsAsBadInput) {
  const std::string gt = write_temp_file("gt7.txt", kTwoPoses);
  const std::string stats = write_temp_file(
      "stats7.csv", std::string(kFrameStatsHeader) + "0,100.0,tracking,1,2,three,4,0\n");
  const std::string dir = ::testing::TempDir() + "/slam_eval_cli_plots7";
  std::filesystem::remove_all(dir);
  const RunResult r = run_slam_eval("-g " + quoted(gt) + " -e " + quoted(gt) + " --plots " +
                                    quoted(dir) + " --frame-stats " + quoted(stats));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("stats7.csv:2:"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir)) << "nothing is written for a bad input";
}

TEST(SlamEvalCli, FrameStatsNeedsPlots) {
  const std::string gt = write_temp_file("gt8.txt", kTwoPoses);
  const RunResult r =
      run_slam_eval("-g " + quoted(gt) + " -e " + quoted(gt) + " --frame-stats x.csv");
  EXPECT_NE(r.exit_code, 0) << r.output;
}

TEST(SlamEvalCli, UnwritablePlotDirectoryFailsAsBadOutput) {
  const std::string gt = write_temp_file("gt9.txt", kTwoPoses);
  // A directory below a regular file cannot exist, even for root.
  const std::string file = write_temp_file("not_a_dir9", "x\n");
  const RunResult r =
      run_slam_eval("-g " + quoted(gt) + " -e " + quoted(gt) + " --plots " + quoted(file + "/p"));
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("plot directory"), std::string::npos) << r.output;
}

}  // namespace

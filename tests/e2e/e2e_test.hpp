#pragma once

// What the end-to-end tests share: where the executables, the one-host DDS
// profile and the fr1 window are, and a fixture with a scratch folder per
// test process. The folder is kept when the test fails (or with
// RGBD_KEEP_TEST_FILES set), for its logs.

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace rgbd::test {

inline const std::string kBin = RGBD_BIN_DIR;
inline const std::string kOneHostXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
inline const std::string kFr1 = "rgbd_dataset_freiburg1_xyz";

class ScratchDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string suite =
        ::testing::UnitTest::GetInstance()->current_test_info()->test_suite_name();
    dir_ = std::filesystem::temp_directory_path() / (suite + "_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure() && !std::getenv("RGBD_KEEP_TEST_FILES")) std::filesystem::remove_all(dir_);
    // Processes clean up after killed ones when they start; this is for the
    // next test program's first seconds.
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) std::fprintf(stderr, "shm clean\n");
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  std::filesystem::path dir_;
};

}  // namespace rgbd::test

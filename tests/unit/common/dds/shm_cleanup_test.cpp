// Leftover shared memory of killed processes: zombie Fast DDS ports and
// segments are removed, files a live process holds are not.

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "common/dds/shm_cleanup.hpp"
#include "tests/process_util.hpp"

namespace rgbd::dds {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

void touch(const fs::path& p) {
  std::ofstream(p) << "x";
}

TEST(ShmCleanup, RemovesUnlockedPortsAndSegmentsAndKeepsLockedOnes) {
  const fs::path dir = fs::temp_directory_path() / ("shm_cleanup_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  // A dead port (segment, lock, mutex), a dead segment, a live port, and an
  // unrelated file that merely ends like a lock.
  for (const char* f : {"fastrtps_port7411", "fastrtps_port7411_el", "sem.fastrtps_port7411_mutex",
                        "fastrtps_0123456789abcdef", "fastrtps_0123456789abcdef_el",
                        "fastrtps_port7412", "fastrtps_port7412_el", "other_el"})
    touch(dir / f);
  const int held = ::open((dir / "fastrtps_port7412_el").c_str(), O_WRONLY);
  ASSERT_GE(held, 0);
  ASSERT_EQ(::flock(held, LOCK_EX | LOCK_NB), 0);

  const ShmCleanup c = clean_zombie_shm(dir.string());
  EXPECT_EQ(c.ports_removed, 1u);
  EXPECT_EQ(c.segments_removed, 1u);
  EXPECT_EQ(c.in_use, 1u);
  std::set<std::string> left;
  for (const auto& e : fs::directory_iterator(dir)) left.insert(e.path().filename().string());
  EXPECT_EQ(left, (std::set<std::string>{"fastrtps_port7412", "fastrtps_port7412_el", "other_el"}));
  ::close(held);
  fs::remove_all(dir);
}

std::set<std::string> fastdds_files() {
  std::set<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/dev/shm", ec)) {
    const std::string n = e.path().filename().string();
    if (n.find("fastrtps_") != std::string::npos) names.insert(n);
  }
  return names;
}

// The real thing: a DDS process killed with SIGKILL leaves its files; the
// cleanup (what every process runs before its first participant) removes them.
TEST(ShmCleanup, RemovesWhatAKilledDdsProcessLeftBehind) {
  const std::string xml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
  (void)clean_zombie_shm();
  const std::set<std::string> before = fastdds_files();
  test::ChildProcess child({RGBD_DDS_ECHO, "sub", xml, "217", "1000000", "/dev/null"});
  ASSERT_TRUE(child.started());
  std::set<std::string> during;
  for (int i = 0; i < 100 && during.size() <= before.size(); ++i) {
    std::this_thread::sleep_for(50ms);
    during = fastdds_files();
  }
  ASSERT_GT(during.size(), before.size()) << "the child made no shared memory";
  child.signal(SIGKILL);
  child.wait(5s);
  const std::set<std::string> after_kill = fastdds_files();
  size_t leftovers = 0;
  for (const auto& n : after_kill) leftovers += before.count(n) == 0;
  ASSERT_GT(leftovers, 0u) << "SIGKILL left nothing: nothing to test";

  (void)clean_zombie_shm();
  size_t still_there = 0;
  for (const auto& n : fastdds_files()) still_there += before.count(n) == 0 && during.count(n) > 0;
  EXPECT_EQ(still_there, 0u);
}

}  // namespace
}  // namespace rgbd::dds

// The result files are written to a temporary file and renamed (issue 8:
// "a crash never leaves half a file"). A child process rewrites one file
// with large, self-checking contents in a loop and is killed with SIGKILL
// at random moments; after every kill the file must be absent or exactly one
// complete version. One writer does it all: rgbd::write_file_atomically
// (trajectories via write_trajectory, CSV, SVG, JSON, the .bt / .ot maps,
// the autosave and its resume state).

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include "common/file_io.hpp"
#include "common/result.hpp"
#include "common/tum_io.hpp"

namespace rgbd {
namespace {

namespace fs = std::filesystem;
using Writer = std::function<Status(const std::string&, const std::string&)>;

// Version `v`: a header with the version and the size, a body derived from
// the version, and a trailer; a prefix of it, or a mix of two versions, does
// not pass complete_version().
std::string version_content(uint64_t v) {
  constexpr size_t kBody = 1 << 20;
  const std::string header = "version " + std::to_string(v) + " size " + std::to_string(kBody);
  std::string s = header + "\n";
  s.reserve(header.size() + kBody + 64);
  for (size_t i = 0; i < kBody; ++i) s.push_back(static_cast<char>('a' + (i + v) % 26));
  s += "\nend of version " + std::to_string(v) + "\n";
  return s;
}

// The version the bytes are a complete copy of, or -1.
long long complete_version(const std::string& bytes) {
  unsigned long long v = 0;
  if (std::sscanf(bytes.c_str(), "version %llu", &v) != 1) return -1;
  return bytes == version_content(v) ? static_cast<long long>(v) : -1;
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct CrashStats {
  int kills = 0;
  int complete = 0;          // the file existed and was one whole version
  int absent = 0;            // killed before the first rename
  int killed_mid_write = 0;  // a temporary file was left: the kill hit a write
  long long last_version = -1;
};

// How long one write takes here (the sync dominates: 5-60 ms on this disk),
// so that the kills spread over the first few writes wherever the test runs.
std::chrono::microseconds time_one_write(const Writer& write, const fs::path& file) {
  const auto start = std::chrono::steady_clock::now();
  EXPECT_TRUE(write(file.string(), version_content(0)));
  const auto took = std::chrono::duration_cast<std::chrono::microseconds>(
      std::chrono::steady_clock::now() - start);
  fs::remove(file);
  return took;
}

// Kills a rewriting child `rounds` times; every outcome is checked.
CrashStats crash_while_writing(const Writer& write, const fs::path& dir, int rounds) {
  const fs::path file = dir / "result.txt";
  const auto one = time_one_write(write, file);
  std::mt19937 rng(12345);
  std::uniform_int_distribution<long long> delay_us(one.count() / 5, 3 * one.count());
  CrashStats stats;
  uint64_t next_version = 0;
  for (int r = 0; r < rounds; ++r) {
    const uint64_t first = next_version;
    const pid_t child = ::fork();
    if (child == 0) {
      // Only writes until killed: nothing of the test framework runs here.
      for (uint64_t v = first;; ++v) {
        if (!write(file.string(), version_content(v))) ::_exit(3);
      }
    }
    EXPECT_GT(child, 0);
    if (child <= 0) return stats;
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    EXPECT_TRUE(WIFSIGNALED(status)) << "the writer failed (exit " << WEXITSTATUS(status) << ")";
    ++stats.kills;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      if (name == "result.txt") continue;
      EXPECT_EQ(name.rfind("result.txt.tmp", 0), 0u) << "unexpected file " << name;
      ++stats.killed_mid_write;
      fs::remove(e.path());  // the next child starts as a fresh run would
    }
    if (!fs::exists(file)) {
      ++stats.absent;
      EXPECT_EQ(stats.last_version, -1) << "a complete file went missing in round " << r;
      continue;
    }
    const long long v = complete_version(read_all(file));
    EXPECT_GE(v, 0) << "round " << r << ": half a file (" << fs::file_size(file) << " bytes)";
    if (v < 0) return stats;
    EXPECT_GE(v, stats.last_version) << "an older version came back";
    stats.last_version = v;
    ++stats.complete;
    next_version = static_cast<uint64_t>(v) + 1000;  // tell the rounds' versions apart
  }
  return stats;
}

class AtomicWriteCrash : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("atomic_write_crash_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void check(const Writer& write, const char* name) {
    const CrashStats s = crash_while_writing(write, dir_, 25);
    std::printf("%s: %d kills, %d complete, %d absent, %d killed mid-write\n", name, s.kills,
                s.complete, s.absent, s.killed_mid_write);
    EXPECT_EQ(s.kills, 25);
    EXPECT_EQ(s.complete + s.absent, s.kills);
    // Else the kills missed the writes and the test proved nothing.
    EXPECT_GE(s.killed_mid_write, 4);
    EXPECT_GE(s.complete, 4);
  }
  fs::path dir_;
};

TEST_F(AtomicWriteCrash, AKilledWriterLeavesNoHalfFileAndItsLeftoversGoNextTime) {
  check([](const std::string& p, const std::string& c) { return write_file_atomically(p, c); },
        "rgbd::write_file_atomically");
  // The kills left temporary files of dead processes; the next write removes
  // them (and a live writer's stays).
  const auto temporaries = [&] {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir_))
      if (e.path().filename().string().find(".tmp.") != std::string::npos) ++n;
    return n;
  };
  const std::string live =
      (dir_ / "file.bin").string() + ".tmp." + std::to_string(::getpid()) + ".999999";
  std::ofstream(live) << "a write of this process in progress";
  ASSERT_TRUE(write_file_atomically((dir_ / "file.bin").string(), version_content(1)).ok());
  EXPECT_EQ(temporaries(), 1);
  EXPECT_TRUE(fs::exists(live));
}

// When the new file cannot be written (here: the file size limit), the
// existing trajectory stays whole and untouched, and no temporary is left.
TEST_F(AtomicWriteCrash, TrajectoryWriterKeepsTheOldFileWhenTheNewOneCannotBeWritten) {
  Trajectory t(3);
  for (size_t i = 0; i < t.size(); ++i) t[i].stamp_ns = 1'000'000'000LL * static_cast<int64_t>(i);
  const fs::path file = dir_ / "trajectory.txt";
  ASSERT_TRUE(write_trajectory(file.string(), t));
  const std::string before = read_all(file);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::signal(SIGXFSZ, SIG_IGN);  // write() fails with EFBIG instead
    const rlimit limit{512, 512};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    Trajectory longer(500);
    const Status written = write_trajectory(file.string(), longer);
    ::_exit(written.ok() ? 0 : (written.error().find("cannot write") != std::string::npos ? 3 : 4));
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3) << "the write must fail with the reason";
  EXPECT_EQ(read_all(file), before);
  auto read = read_trajectory(file.string());
  ASSERT_TRUE(read.ok()) << read.error();
  EXPECT_EQ(read->size(), 3u);
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
}

}  // namespace
}  // namespace rgbd

// Two hosts on one machine: slam_server in one network namespace ("the
// laptop"), sensor_agent in another ("the robot"), joined only by a veth pair,
// both on the LAN profile as shipped (deploy/dds/lan.xml, rgbd_lan: UDPv4
// only, multicast discovery). The agent replays the first 60 fr1 frames with
// reliable pacing and the server must get every one of them.
//
// Nothing can leave the machine: each process sees only lo and its end of the
// veth, which is checked from the process's own /proc entry while it runs,
// as is what it maps from /dev/shm (no SHM transport, no shared memory
// between the two).
// Each namespace gets a multicast route over its veth because discovery
// multicasts to 239.255.0.1: with only the /24 route (a real host has its
// default route too) that address is unreachable and the two never matched.
// With the route, the profile works as shipped, so no test profile is needed.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "clients/eval/trajectory_eval.hpp"
#include "common/tum_io.hpp"
#include "tests/process_util.hpp"
#include "tests/test_data.hpp"

namespace rgbd {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

const std::string kLanXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/lan.xml";
const std::string kLanProfile = "rgbd_lan";
const std::string kFr1 = "rgbd_dataset_freiburg1_xyz";
constexpr uint64_t kFrames = 60;
// Namespaces are named kPrefix + role + "_" + pid, so that a later run can
// tell which ones a crashed run left behind.
const std::string kPrefix = "rgbd_e2e_";

struct CommandResult {
  int code = -1;
  std::string output;
};

CommandResult run(const std::string& command) {
  CommandResult result;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return result;
  char buffer[4096];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) result.output.append(buffer, n);
  const int status = ::pclose(pipe);
  result.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// posix_spawn does not search PATH, and ctest may run without /usr/sbin in it.
std::string find_ip() {
  for (const char* candidate : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"})
    if (::access(candidate, X_OK) == 0) return candidate;
  return {};
}

void remove_stale_namespaces(const std::string& ip) {
  std::istringstream list(run(ip + " netns list").output);
  std::string line;
  while (std::getline(list, line)) {
    const std::string name = line.substr(0, line.find(' '));
    if (name.rfind(kPrefix, 0) != 0) continue;
    const pid_t owner = std::atoi(name.substr(name.rfind('_') + 1).c_str());
    if (owner <= 0 || ::kill(owner, 0) == 0 || errno != ESRCH) continue;
    // A killed test leaves its children running in the namespace.
    std::istringstream pids(run(ip + " netns pids " + name).output);
    for (pid_t pid = 0; pids >> pid;) ::kill(pid, SIGKILL);
    run(ip + " netns del " + name);
    std::error_code ec;
    fs::remove_all(fs::temp_directory_path() / ("rgbd_two_host_" + std::to_string(owner)), ec);
  }
}

// Two namespaces joined by a veth pair; deleted in the destructor, so on every
// way out of the test, failed assertions included. Deleting a namespace
// destroys its end of the veth and with it the pair.
class NamespacePair {
 public:
  explicit NamespacePair(std::string ip) : ip_(std::move(ip)) {
    const std::string pid = std::to_string(::getpid());
    const std::string subnet = "10.77." + std::to_string(::getpid() % 250 + 1);
    a_ = {kPrefix + "a_" + pid, "rva" + pid, subnet + ".1"};
    b_ = {kPrefix + "b_" + pid, "rvb" + pid, subnet + ".2"};
  }
  ~NamespacePair() {
    for (const Host* host : {&a_, &b_})
      if (host->created) run(ip_ + " netns del " + host->name);
  }
  NamespacePair(const NamespacePair&) = delete;
  NamespacePair& operator=(const NamespacePair&) = delete;

  struct Host {
    std::string name;
    std::string veth;
    std::string address;
    bool created = false;
  };

  // Empty on success, else the command that failed and what it said.
  std::string create() {
    for (Host* host : {&a_, &b_}) {
      if (auto error = step("netns add " + host->name); !error.empty()) return error;
      host->created = true;
    }
    if (auto error = step("link add " + a_.veth + " netns " + a_.name + " type veth peer name " +
                          b_.veth + " netns " + b_.name);
        !error.empty())
      return error;
    for (const Host* host : {&a_, &b_}) {
      const std::string in = "-n " + host->name + " ";
      for (const std::string& command :
           {in + "addr add " + host->address + "/24 dev " + host->veth, in + "link set lo up",
            in + "link set " + host->veth + " up",
            in + "route add 224.0.0.0/4 dev " + host->veth}) {
        if (auto error = step(command); !error.empty()) return error;
      }
    }
    return {};
  }

  const Host& a() const { return a_; }
  const Host& b() const { return b_; }

  // A counter of the veth end in `host`, from inside its namespace.
  uint64_t veth_counter(const Host& host, const std::string& counter) const {
    const CommandResult r = run(ip_ + " netns exec " + host.name + " cat /sys/class/net/" +
                                host.veth + "/statistics/" + counter);
    return r.code == 0 ? std::stoull(r.output) : 0;
  }

 private:
  std::string step(const std::string& arguments) {
    const CommandResult r = run(ip_ + " " + arguments);
    return r.code == 0 ? std::string() : "'ip " + arguments + "': " + r.output;
  }

  std::string ip_;
  Host a_;
  Host b_;
};

// What one child process looked like from its own /proc entry, sampled while
// it ran.
struct Observation {
  int samples = 0;
  bool in_wrong_namespace = false;
  std::set<std::string> interfaces;
  std::set<std::string> shm_paths;
};

uint64_t inode_of(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<uint64_t>(st.st_ino) : 0;
}

// One sample of `pid`, if it is (still) `exe`: until `ip netns exec` has
// entered the namespace and exec'd, the pid is ip itself, and after the child
// is reaped the pid may belong to someone else.
void sample(pid_t pid, const fs::path& exe, const std::string& netns, Observation* seen) {
  const fs::path proc = "/proc/" + std::to_string(pid);
  std::error_code ec;
  if (fs::read_symlink(proc / "exe", ec) != exe || ec) return;
  ++seen->samples;
  if (inode_of((proc / "ns" / "net").string()) != inode_of("/run/netns/" + netns))
    seen->in_wrong_namespace = true;
  // /proc/PID/net/dev lists the interfaces of the process's own namespace.
  std::istringstream dev(read_text(proc / "net" / "dev"));
  std::string line;
  for (int header = 0; header < 2 && std::getline(dev, line); ++header) {
  }
  while (std::getline(dev, line)) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    const size_t start = line.find_first_not_of(' ');
    seen->interfaces.insert(line.substr(start, colon - start));
  }
  // The SHM transport maps its segments and port files from /dev/shm for as
  // long as the participant lives, so a sample during the run cannot miss it.
  std::istringstream maps(read_text(proc / "maps"));
  while (std::getline(maps, line)) {
    const size_t at = line.find("/dev/shm/");
    if (at != std::string::npos) seen->shm_paths.insert(line.substr(at));
  }
  for (const auto& fd : fs::directory_iterator(proc / "fd", ec)) {
    const fs::path target = fs::read_symlink(fd.path(), ec);
    if (!ec && target.string().rfind("/dev/shm/", 0) == 0) seen->shm_paths.insert(target);
  }
}

std::string describe(const std::set<std::string>& items) {
  std::string text;
  for (const auto& item : items) text += (text.empty() ? "" : ", ") + item;
  return text;
}

TEST(TwoHostNetns, AgentAndServerOnTwoNamespacesLoseNoFrameOverUdp) {
  RGBD_REQUIRE_DATA(kFr1);
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to create network namespaces (ip netns add)";
  const std::string ip = find_ip();
  if (ip.empty()) GTEST_SKIP() << "the 'ip' tool (iproute2) is not installed";
  if (run(ip + " netns list").code != 0) GTEST_SKIP() << "'ip netns' is not available";

  // The profile under test must carry no shared memory: with the built-in
  // transports on, Fast DDS 2.9 adds SHM by itself.
  const std::string xml = read_text(kLanXml);
  ASSERT_NE(xml.find("<participant profile_name=\"" + kLanProfile + "\">"), std::string::npos);
  EXPECT_EQ(xml.find("<type>SHM</type>"), std::string::npos) << kLanXml;
  EXPECT_NE(xml.find("<useBuiltinTransports>false</useBuiltinTransports>"), std::string::npos);

  remove_stale_namespaces(ip);
  const auto started = std::chrono::steady_clock::now();
  NamespacePair hosts(ip);
  if (const std::string error = hosts.create(); !error.empty())
    GTEST_SKIP() << "cannot set up the two network namespaces: " << error;

  const fs::path dir = fs::temp_directory_path() / ("rgbd_two_host_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  struct RemoveDir {
    fs::path dir;
    ~RemoveDir() {
      std::error_code ec;
      fs::remove_all(dir, ec);
    }
  } remove_dir{dir};

  // The namespaces already keep these runs apart from everything else; a
  // domain of its own only makes a stray participant on the host irrelevant.
  const std::string domain = std::to_string(::getpid() % 200 + 1);
  const fs::path server_exe = fs::canonical(RGBD_BIN_DIR "/slam_server");
  const fs::path agent_exe = fs::canonical(RGBD_BIN_DIR "/sensor_agent");
  const std::string trajectory = (dir / "trajectory.txt").string();
  const uint64_t veth_rx_before = hosts.veth_counter(hosts.a(), "rx_bytes");

  test::ChildProcess server({ip, "netns", "exec", hosts.a().name, server_exe.string(), "--dds",
                             "--domain", domain, "--dds-xml", kLanXml, "--dds-profile", kLanProfile,
                             "--frames-qos", "replay", "--trajectory", trajectory},
                            (dir / "server.log").string());
  ASSERT_TRUE(server.started());
  test::ChildProcess agent({ip, "netns", "exec", hosts.b().name, agent_exe.string(), "--source",
                            "tum:" + test::data_path(kFr1), "--pace", "reliable", "--domain",
                            domain, "--dds-xml", kLanXml, "--dds-profile", kLanProfile,
                            "--max-frames", std::to_string(kFrames), "--match-timeout", "20"},
                           (dir / "agent.log").string());
  ASSERT_TRUE(agent.started());

  Observation server_seen, agent_seen;
  std::mutex seen_mutex;
  std::atomic<bool> stop_sampling{false};
  // Once reaped, a pid may be reused (other engineers' agents run here too).
  std::atomic<bool> agent_reaped{false};
  std::thread sampler([&] {
    while (!stop_sampling) {
      {
        std::lock_guard<std::mutex> lock(seen_mutex);
        sample(server.pid(), server_exe, hosts.a().name, &server_seen);
        if (!agent_reaped) sample(agent.pid(), agent_exe, hosts.b().name, &agent_seen);
      }
      std::this_thread::sleep_for(50ms);
    }
  });
  struct JoinSampler {
    std::atomic<bool>& stop;
    std::thread& thread;
    ~JoinSampler() {
      stop = true;
      if (thread.joinable()) thread.join();
    }
  } join_sampler{stop_sampling, sampler};

  // Bounds that keep even a failing run under a minute; a good run takes a
  // few seconds.
  const int agent_code = agent.wait(40s);
  agent_reaped = true;
  // A failed agent sends no end of stream: do not wait for the server then.
  if (agent_code != 0) server.signal(SIGTERM);
  const int server_code = server.wait(15s);
  stop_sampling = true;
  sampler.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  std::printf("two-host run: %.1f s (namespaces, discovery, %llu frames, final solve)\n", seconds,
              static_cast<unsigned long long>(kFrames));
  RecordProperty("seconds", std::to_string(seconds));

  const std::string server_log = server.output();
  const std::string agent_log = agent.output();
  const std::string logs = "\n--- server ---\n" + server_log + "\n--- agent ---\n" + agent_log;
  ASSERT_EQ(agent_code, 0) << logs;
  ASSERT_EQ(server_code, 0) << logs;

  // Each process ran in its namespace and saw nothing but lo and its veth.
  std::lock_guard<std::mutex> lock(seen_mutex);
  ASSERT_GT(server_seen.samples, 0) << "the server was never seen running";
  ASSERT_GT(agent_seen.samples, 0) << "the agent was never seen running";
  EXPECT_FALSE(server_seen.in_wrong_namespace);
  EXPECT_FALSE(agent_seen.in_wrong_namespace);
  EXPECT_EQ(server_seen.interfaces, (std::set<std::string>{"lo", hosts.a().veth}))
      << describe(server_seen.interfaces);
  EXPECT_EQ(agent_seen.interfaces, (std::set<std::string>{"lo", hosts.b().veth}))
      << describe(agent_seen.interfaces);
  // No SHM transport: it would show as /dev/shm/fastrtps_* (segments and
  // port files). Fast DDS's data sharing is another matter: it is on (AUTO)
  // for endpoints of plain types whatever the transports, so the small
  // fixed-size topics get /dev/shm/fast_datasharing_<GUID prefix>_<entity>
  // segments, each process its own. Data goes through such a segment only
  // if the reader maps the writer's, so the check is that neither process
  // maps a segment named after the other's participant.
  const auto shm_transport = [](const Observation& o) {
    std::set<std::string> found;
    for (const auto& p : o.shm_paths)
      if (p.find("/dev/shm/fastrtps_") == 0 || p.find("/dev/shm/sem.fastrtps_") == 0)
        found.insert(p);
    return found;
  };
  const auto datasharing_owners = [](const Observation& o) {
    std::set<std::string> owners;
    const std::string tag = "/dev/shm/fast_datasharing_";
    for (const auto& p : o.shm_paths)
      if (p.find(tag) == 0)
        owners.insert(p.substr(tag.size(), p.find('_', tag.size()) - tag.size()));
    return owners;
  };
  EXPECT_TRUE(shm_transport(server_seen).empty()) << describe(server_seen.shm_paths);
  EXPECT_TRUE(shm_transport(agent_seen).empty()) << describe(agent_seen.shm_paths);
  const std::set<std::string> server_owners = datasharing_owners(server_seen);
  const std::set<std::string> agent_owners = datasharing_owners(agent_seen);
  EXPECT_LE(server_owners.size(), 1u) << describe(server_seen.shm_paths);
  EXPECT_LE(agent_owners.size(), 1u) << describe(agent_seen.shm_paths);
  for (const auto& owner : server_owners)
    EXPECT_EQ(agent_owners.count(owner), 0u) << "shared: " << owner;
  std::printf("shared memory mapped: server {%s}, agent {%s}\n",
              describe(server_seen.shm_paths).c_str(), describe(agent_seen.shm_paths).c_str());

  // The agent sent every frame, none bad or dropped.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      agent_log, m,
      std::regex(R"(agent_result frames_sent=(\d+) frames_bad=(\d+) .*color_bytes_per_frame=(\d+) )"
                 R"(depth_bytes_per_frame=(\d+))")))
      << logs;
  EXPECT_EQ(std::stoull(m[1]), kFrames);
  EXPECT_EQ(std::stoull(m[2]), 0u);
  const uint64_t payload = kFrames * (std::stoull(m[3]) + std::stoull(m[4]));
  EXPECT_NE(agent_log.find("dropped 0"), std::string::npos) << logs;

  // The server got them all, in sequence, and the end of stream.
  ASSERT_TRUE(std::regex_search(
      server_log, m,
      std::regex(R"(DDS: (\d+) frames received, (\d+) rejected[^,]*, (\d+) missing \(sequence )"
                 R"(gaps\), (\d+) dropped;.* end of stream received \((\d+) frames announced\))")))
      << logs;
  EXPECT_EQ(std::stoull(m[1]), kFrames);
  EXPECT_EQ(std::stoull(m[2]), 0u);
  EXPECT_EQ(std::stoull(m[3]), 0u);
  EXPECT_EQ(std::stoull(m[4]), 0u);
  EXPECT_EQ(std::stoull(m[5]), kFrames);
  auto poses = read_trajectory(trajectory);
  ASSERT_TRUE(poses.ok()) << poses.error();
  EXPECT_EQ(poses->size(), kFrames);

  // And the frames really crossed the veth (not some other path).
  const uint64_t veth_rx = hosts.veth_counter(hosts.a(), "rx_bytes") - veth_rx_before;
  EXPECT_GE(veth_rx, payload) << "the server's veth received " << veth_rx << " bytes, frames were "
                              << payload;
  std::printf("server veth received %.1f MB for %.1f MB of frames\n", veth_rx / 1e6, payload / 1e6);
}

// ---------------------------------------------------------------------------
// The same two hosts over a lossy link. The kernel has no netem qdisc, so
// both processes drop datagrams in user space (--dds-test-loss: Fast DDS's
// test UDP transport, no SHM; discovery and liveliness pass). The agent's
// "test loss" line counts what was dropped, DATA_FRAG (frame fragments)
// separately, so each test checks that the loss hit the frames themselves.

struct LossCounts {
  uint64_t dropped = 0;
  uint64_t datagrams = 0;
  uint64_t frag_dropped = 0;
  uint64_t frag_datagrams = 0;
};

std::optional<LossCounts> loss_counts(const std::string& log) {
  std::smatch m;
  if (!std::regex_search(log, m,
                         std::regex(R"(test loss: dropped (\d+) of (\d+) user datagrams sent )"
                                    R"(\((\d+) of (\d+) with DATA_FRAG\))")))
    return std::nullopt;
  return LossCounts{std::stoull(m[1]), std::stoull(m[2]), std::stoull(m[3]), std::stoull(m[4])};
}

struct ServerCounts {
  uint64_t received = 0;
  uint64_t rejected = 0;
  uint64_t missing = 0;
  uint64_t poses = 0;
  bool end_of_stream = false;
  uint64_t announced = 0;
  // The last slam/status record.
  uint64_t status_in = 0;
  uint64_t status_out = 0;
  uint64_t status_dropped = 0;
};

std::optional<ServerCounts> server_counts(const std::string& log) {
  std::smatch m;
  ServerCounts c;
  if (!std::regex_search(
          log, m,
          std::regex(R"(DDS: (\d+) frames received, (\d+) rejected[^,]*, (\d+) missing \(sequence )"
                     R"(gaps\), \d+ dropped; published (\d+) poses.* end of stream )"
                     R"((received|not received) \((\d+) frames announced\))")))
    return std::nullopt;
  c.received = std::stoull(m[1]);
  c.rejected = std::stoull(m[2]);
  c.missing = std::stoull(m[3]);
  c.poses = std::stoull(m[4]);
  c.end_of_stream = m[5] == "received";
  c.announced = std::stoull(m[6]);
  if (!std::regex_search(
          log, m, std::regex(R"(DDS slam/status: frames_in=(\d+) frames_out=(\d+) dropped=(\d+))")))
    return std::nullopt;
  c.status_in = std::stoull(m[1]);
  c.status_out = std::stoull(m[2]);
  c.status_dropped = std::stoull(m[3]);
  return c;
}

class LossyLink : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(test::data_path(kFr1))) GTEST_SKIP() << "no " << kFr1 << " data";
    if (::geteuid() != 0) GTEST_SKIP() << "needs root to create network namespaces (ip netns add)";
    ip_ = find_ip();
    if (ip_.empty()) GTEST_SKIP() << "the 'ip' tool (iproute2) is not installed";
    if (run(ip_ + " netns list").code != 0) GTEST_SKIP() << "'ip netns' is not available";
    remove_stale_namespaces(ip_);
    hosts_ = std::make_unique<NamespacePair>(ip_);
    if (const std::string error = hosts_->create(); !error.empty())
      GTEST_SKIP() << "cannot set up the two network namespaces: " << error;
    dir_ = fs::temp_directory_path() / ("rgbd_two_host_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    domain_ = std::to_string(::getpid() % 200 + 1);
  }
  void TearDown() override {
    hosts_.reset();
    std::error_code ec;
    if (!HasFailure()) fs::remove_all(dir_, ec);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // slam_server in host a, sensor_agent in host b, both dropping `loss` %
  // of their user datagrams; `server_args` and `agent_args` are appended.
  struct Run {
    int server_code = -1;
    int agent_code = -1;
    std::string server_log;
    std::string agent_log;
    double seconds = 0.0;
  };
  Run run_pair(const std::string& loss, const std::vector<std::string>& server_args,
               const std::vector<std::string>& agent_args) {
    const auto started = std::chrono::steady_clock::now();
    std::vector<std::string> server_cmd = {ip_,
                                           "netns",
                                           "exec",
                                           hosts_->a().name,
                                           RGBD_BIN_DIR "/slam_server",
                                           "--dds",
                                           "--domain",
                                           domain_,
                                           "--dds-xml",
                                           kLanXml,
                                           "--dds-profile",
                                           kLanProfile,
                                           "--dds-test-loss",
                                           loss,
                                           "--trajectory",
                                           path("dds.txt")};
    server_cmd.insert(server_cmd.end(), server_args.begin(), server_args.end());
    std::vector<std::string> agent_cmd = {ip_,
                                          "netns",
                                          "exec",
                                          hosts_->b().name,
                                          RGBD_BIN_DIR "/sensor_agent",
                                          "--source",
                                          "tum:" + test::data_path(kFr1),
                                          "--domain",
                                          domain_,
                                          "--dds-xml",
                                          kLanXml,
                                          "--dds-profile",
                                          kLanProfile,
                                          "--dds-test-loss",
                                          loss};
    agent_cmd.insert(agent_cmd.end(), agent_args.begin(), agent_args.end());
    test::ChildProcess server(server_cmd, path("server.log"));
    // A live agent does not wait for a subscriber: start it once the
    // server's reader exists, so that only discovery costs frames.
    const auto ready_by = std::chrono::steady_clock::now() + 20s;
    while (server.output().find("waiting for frames") == std::string::npos &&
           std::chrono::steady_clock::now() < ready_by && server.running())
      std::this_thread::sleep_for(50ms);
    test::ChildProcess agent(agent_cmd, path("agent.log"));
    Run r;
    r.agent_code = agent.wait(40s);
    if (r.agent_code != 0) server.signal(SIGTERM);
    r.server_code = server.wait(20s);
    r.server_log = server.output();
    r.agent_log = agent.output();
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return r;
  }

  std::string ip_;
  std::unique_ptr<NamespacePair> hosts_;
  fs::path dir_;
  std::string domain_;
};

// Reliable replay (reliable pace, replay QoS) with 20 % of the datagrams
// lost both ways: repair must bring every frame, and the trajectory must be
// the offline run's within 1 mm of ATE.
TEST_F(LossyLink, ReliableReplayAt20PercentLossLosesNoFrameAndMatchesTheOfflineRun) {
  constexpr uint64_t kReplayFrames = 60;
  const std::string folder = test::data_path(kFr1);
  test::ChildProcess offline({RGBD_BIN_DIR "/slam_server", "--dataset", folder, "--max-frames",
                              std::to_string(kReplayFrames), "--trajectory", path("offline.txt")},
                             path("offline.log"));
  ASSERT_EQ(offline.wait(120s), 0) << offline.output();

  const Run r = run_pair("20", {"--frames-qos", "replay"},
                         {"--pace", "reliable", "--max-frames", std::to_string(kReplayFrames),
                          "--match-timeout", "20"});
  std::printf("reliable replay at 20 %% loss: %.1f s\n", r.seconds);
  RecordProperty("seconds", std::to_string(r.seconds));
  const std::string logs = "\n--- server ---\n" + r.server_log + "\n--- agent ---\n" + r.agent_log;
  ASSERT_EQ(r.agent_code, 0) << logs;
  ASSERT_EQ(r.server_code, 0) << logs;

  // The loss was real and hit the frame fragments.
  const auto agent_loss = loss_counts(r.agent_log);
  const auto server_loss = loss_counts(r.server_log);
  ASSERT_TRUE(agent_loss && server_loss) << logs;
  std::printf(
      "agent dropped %llu of %llu datagrams (%llu of %llu DATA_FRAG), server %llu of %llu\n",
      static_cast<unsigned long long>(agent_loss->dropped),
      static_cast<unsigned long long>(agent_loss->datagrams),
      static_cast<unsigned long long>(agent_loss->frag_dropped),
      static_cast<unsigned long long>(agent_loss->frag_datagrams),
      static_cast<unsigned long long>(server_loss->dropped),
      static_cast<unsigned long long>(server_loss->datagrams));
  // Each frame is several fragments; 60 frames give hundreds of them.
  EXPECT_GE(agent_loss->frag_datagrams, 3 * kReplayFrames);
  EXPECT_GE(agent_loss->frag_dropped, agent_loss->frag_datagrams / 10);
  EXPECT_LE(agent_loss->frag_dropped, agent_loss->frag_datagrams * 3 / 10);
  EXPECT_GT(server_loss->dropped, 0u);  // acks and acknacks were lost too

  // Every frame arrived anyway, none missing, and the end of stream.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.agent_log, m,
                                std::regex(R"(agent_result frames_sent=(\d+) frames_bad=(\d+))")))
      << logs;
  EXPECT_EQ(std::stoull(m[1]), kReplayFrames);
  const auto c = server_counts(r.server_log);
  ASSERT_TRUE(c) << logs;
  EXPECT_EQ(c->received, kReplayFrames);
  EXPECT_EQ(c->rejected, 0u);
  EXPECT_EQ(c->missing, 0u);
  EXPECT_EQ(c->status_dropped, 0u);
  EXPECT_TRUE(c->end_of_stream);
  EXPECT_EQ(c->announced, kReplayFrames);

  auto groundtruth = read_trajectory(folder + "/groundtruth.txt");
  auto dds = read_trajectory(path("dds.txt"));
  auto off = read_trajectory(path("offline.txt"));
  ASSERT_TRUE(groundtruth.ok() && dds.ok() && off.ok());
  ASSERT_EQ(dds->size(), kReplayFrames);
  ASSERT_EQ(off->size(), kReplayFrames);
  for (size_t i = 0; i < dds->size(); ++i) ASSERT_EQ((*dds)[i].stamp_ns, (*off)[i].stamp_ns);
  auto ate_dds = eval::evaluate_ate(*groundtruth, *dds);
  auto ate_off = eval::evaluate_ate(*groundtruth, *off);
  ASSERT_TRUE(ate_dds.ok() && ate_off.ok());
  std::printf("ATE over the lossy link %.2f mm, offline %.2f mm\n", ate_dds->stats.rmse * 1e3,
              ate_off->stats.rmse * 1e3);
  EXPECT_LE(std::abs(ate_dds->stats.rmse - ate_off->stats.rmse), 0.001);
}

// Live: the agent sends at the camera's 30 Hz on best-effort frames (pace
// recorded, QoS live), 10 % of the datagrams lost both ways. Lost frames are
// not repaired: the server must count them on slam/status, keep publishing
// poses for the rest, and both processes must end by themselves (the server
// on its idle timeout: a live agent does not wait for its end of stream to
// be delivered). 5 s, not less: on a loaded machine the agent itself stalled
// for 2 s, and the server stopped before the stream's end.
TEST_F(LossyLink, LiveAt30HzWith10PercentLossCountsDropsAndKeepsPosesFlowing) {
  constexpr uint64_t kLiveFrames = 90;  // 3 s at 30 Hz
  const Run r = run_pair(
      "10", {"--frames-qos", "live", "--idle-timeout", "5"},
      {"--pace", "recorded", "--qos", "live", "--max-frames", std::to_string(kLiveFrames)});
  std::printf("live at 10 %% loss: %.1f s\n", r.seconds);
  RecordProperty("seconds", std::to_string(r.seconds));
  const std::string logs = "\n--- server ---\n" + r.server_log + "\n--- agent ---\n" + r.agent_log;
  ASSERT_EQ(r.agent_code, 0) << logs;
  ASSERT_EQ(r.server_code, 0) << logs;

  const auto agent_loss = loss_counts(r.agent_log);
  ASSERT_TRUE(agent_loss) << logs;
  EXPECT_GT(agent_loss->frag_dropped, 0u) << logs;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.agent_log, m,
                                std::regex(R"(agent_result frames_sent=(\d+) frames_bad=(\d+))")))
      << logs;
  const uint64_t sent = std::stoull(m[1]);
  EXPECT_EQ(sent, kLiveFrames);

  const auto c = server_counts(r.server_log);
  ASSERT_TRUE(c) << logs;
  std::printf(
      "live: sent %llu, received %llu, slam/status dropped %llu, agent dropped %llu of %llu "
      "DATA_FRAG\n",
      static_cast<unsigned long long>(sent), static_cast<unsigned long long>(c->received),
      static_cast<unsigned long long>(c->status_dropped),
      static_cast<unsigned long long>(agent_loss->frag_dropped),
      static_cast<unsigned long long>(agent_loss->frag_datagrams));
  // Drops are counted, and no more than were sent and not received.
  EXPECT_GT(c->status_dropped, 0u) << logs;
  EXPECT_GE(c->status_dropped, c->missing);
  EXPECT_LE(c->received + c->status_dropped, sent) << logs;
  EXPECT_EQ(c->status_in, c->received);
  EXPECT_EQ(c->rejected, 0u);
  // A pose for every frame that came, spread over the run.
  EXPECT_EQ(c->poses, c->received);
  EXPECT_EQ(c->status_out, c->poses);
  EXPECT_GE(c->received, sent / 4) << logs;
  auto dds = read_trajectory(path("dds.txt"));
  ASSERT_TRUE(dds.ok()) << dds.error();
  ASSERT_EQ(dds->size(), c->received);
  int64_t widest_gap_ns = 0;
  for (size_t i = 1; i < dds->size(); ++i)
    widest_gap_ns = std::max(widest_gap_ns, (*dds)[i].stamp_ns - (*dds)[i - 1].stamp_ns);
  const double span_s = ((*dds).back().stamp_ns - (*dds).front().stamp_ns) * 1e-9;
  std::printf("poses over %.2f s of the stream's %.2f s, widest gap %.2f s\n", span_s,
              kLiveFrames / 30.0, widest_gap_ns * 1e-9);
  EXPECT_GE(span_s, 0.5 * kLiveFrames / 30.0);
  EXPECT_LE(widest_gap_ns * 1e-9, 1.0);
}

}  // namespace
}  // namespace rgbd

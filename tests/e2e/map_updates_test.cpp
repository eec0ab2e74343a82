// map/updates end to end on a private domain: sensor_agent -> slam_server
// --dds -> map_server, one viewer-like reader present from the start and one
// joining once the run is over. Both mirrors must end exactly at the map
// the server saved on SIGTERM, and the late one must have started from a
// snapshot of the transient-local history. Prints what the updates cost.

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include "common/dds/map_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "common/map_update.hpp"
#include "map_server/core/voxel_delta.hpp"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"
#include "tests/process_util.hpp"
#include "tests/test_data.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kBin = RGBD_BIN_DIR;
const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
const std::string kFr1 = "rgbd_dataset_freiburg1_xyz";
// Faster and with more snapshots than the shipped 0.5 s / 16, so that a run
// of the fr1 window makes several snapshot periods and the late reader's
// history starts inside one.
constexpr double kPeriodS = 0.1;
constexpr int kSnapshotEvery = 4;

// A viewer's half of map/updates: its own participant, a reader with the
// writer's history depth, and a thread feeding a VoxelMirror.
class UpdateReader {
 public:
  struct Seen {
    uint64_t sequence = 0;
    MapUpdateKind kind = MapUpdateKind::kDelta;
    size_t bytes = 0;  // CDR payload
    size_t added = 0, removed = 0, total = 0;
    VoxelChange::Outcome outcome = VoxelChange::kIgnored;
    bool reset = false;
  };

  explicit UpdateReader(uint32_t domain) {
    auto p = dds::Participant::create(kXml, dds::kProfileOneHost, domain);
    if (!p) {
      error_ = p.error();
      return;
    }
    participant_ = std::move(p.value());
    auto sub = Sub::create(*participant_, dds::kTopicMapUpdates,
                           dds::TopicQos::latched(2 * kSnapshotEvery));
    if (!sub) {
      error_ = sub.error();
      return;
    }
    sub_ = std::move(sub.value());
    thread_ = std::thread([this] { loop(); });
  }
  ~UpdateReader() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

  const std::string& error() const { return error_; }

  template <typename F>
  auto with(F f) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return f(mirror_, seen_);
  }
  uint64_t processed() const { return processed_; }
  uint64_t wire_refused() const { return wire_refused_; }

  // Until nothing arrived for `quiet` (or `timeout`).
  void settle(std::chrono::milliseconds quiet, std::chrono::milliseconds timeout) const {
    const auto deadline = Clock::now() + timeout;
    uint64_t last = processed_;
    auto since = Clock::now();
    while (Clock::now() < deadline) {
      std::this_thread::sleep_for(50ms);
      if (processed_ != last) {
        last = processed_;
        since = Clock::now();
      } else if (Clock::now() - since >= quiet) {
        return;
      }
    }
  }

 private:
  using Sub = dds::Subscriber<rgbd_msg::MapUpdatePubSubType>;

  void loop() {
    while (!stop_) {
      auto msg = sub_->take(50ms);
      if (!msg) continue;
      auto record = dds::from_msg(*msg);
      std::lock_guard<std::mutex> lock(mutex_);
      if (!record) {
        ++wire_refused_;
        ADD_FAILURE() << record.error();
      } else {
        const VoxelChange c = mirror_.apply(*record);
        Seen s;
        s.sequence = record->sequence;
        s.kind = record->kind;
        s.bytes = rgbd_msg::MapUpdate::getCdrSerializedSize(*msg);
        s.added = record->added.size();
        s.removed = record->removed.size();
        s.total = record->occupied_total;
        s.outcome = c.outcome;
        s.reset = c.reset;
        seen_.push_back(s);
      }
      ++processed_;
    }
  }

  std::string error_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<Sub> sub_;
  mutable std::mutex mutex_;
  VoxelMirror mirror_;      // guarded by mutex_
  std::vector<Seen> seen_;  // guarded by mutex_
  std::atomic<uint64_t> processed_{0};
  std::atomic<uint64_t> wire_refused_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

struct Sizes {
  size_t n = 0, bytes = 0, max_bytes = 0, keys = 0;
  double mean_bytes() const { return n ? double(bytes) / n : 0.0; }
  double mean_keys() const { return n ? double(keys) / n : 0.0; }
};

class MapUpdates : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("map_updates_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    // Its own: 233 was asked for, but Fast DDS refuses domains above 232 with
    // the default port base ("Calculated port number is too high"). Tests draw
    // from 1..230, map_pipeline has 231; 232 is otherwise only map_query_benchmark.
    domain_ = 232;
  }
  void TearDown() override {
    // Killed first (when still running), so that shm clean sees their files.
    agent_.reset();
    server_.reset();
    mapper_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) std::fprintf(stderr, "shm clean\n");
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // The chain with map/updates every period_s, snapshot_every 4.
  void start(double period_s) {
    {
      std::ofstream config(path("map_server.yaml"));
      config << "updates: {period_s: " << period_s << ", snapshot_every: " << kSnapshotEvery
             << "}\n";
    }
    const std::string d = std::to_string(domain_);
    mapper_ = std::make_unique<test::ChildProcess>(
        std::vector<std::string>{kBin + "/map_server", "--domain", d, "--dds-xml", kXml, "--config",
                                 path("map_server.yaml"), "--map-out", path("map.bt")},
        path("map.log"));
  }

  // slam_server and the agent replaying fr1 into the map server.
  void start_pipeline() {
    const std::string d = std::to_string(domain_);
    server_ = std::make_unique<test::ChildProcess>(
        std::vector<std::string>{kBin + "/slam_server", "--dds", "--domain", d, "--dds-xml", kXml,
                                 "--trajectory", path("trajectory.txt")},
        path("server.log"));
    agent_ = std::make_unique<test::ChildProcess>(
        std::vector<std::string>{kBin + "/sensor_agent", "--source", "tum:" + test::data_path(kFr1),
                                 "--pace", "reliable", "--domain", d, "--dds-xml", kXml},
        path("agent.log"));
  }

  // occupied_leaves of the .ot map_server wrote beside --map-out.
  std::vector<uint64_t> saved_leaves(double* resolution, size_t* nodes) const {
    std::unique_ptr<octomap::AbstractOcTree> file(octomap::AbstractOcTree::read(path("map.ot")));
    if (!file) {
      ADD_FAILURE() << "cannot read " << path("map.ot");
      return {};
    }
    auto* tree = dynamic_cast<octomap::OcTree*>(file.get());
    if (!tree) {
      ADD_FAILURE() << file->getTreeType();
      return {};
    }
    *resolution = tree->getResolution();
    *nodes = tree->size();
    return map::occupied_leaves(*tree);
  }

  fs::path dir_;
  std::unique_ptr<test::ChildProcess> mapper_, server_, agent_;
  uint32_t domain_ = 0;
};

TEST_F(MapUpdates, EarlyAndLateViewersEndAtTheSavedMap) {
  RGBD_REQUIRE_DATA(kFr1);
  UpdateReader early(domain_);
  ASSERT_TRUE(early.error().empty()) << early.error();

  start(kPeriodS);
  test::ChildProcess& mapper = *mapper_;
  // "Early" means matched before anything changes: discovery can take over a
  // second on a loaded machine, longer than the history covers at 10 Hz.
  const auto matched_by = Clock::now() + 30s;
  while (Clock::now() < matched_by &&
         early.with([](const VoxelMirror& m, const auto&) { return m.last_sequence(); }) == 0)
    std::this_thread::sleep_for(20ms);
  ASSERT_EQ(early.with([](const VoxelMirror& m, const auto&) { return m.last_sequence(); }), 1u)
      << mapper.output();
  start_pipeline();
  ASSERT_EQ(agent_->wait(300s), 0) << agent_->output();
  ASSERT_EQ(server_->wait(120s), 0) << server_->output();
  // The run is over; the map may still be integrating its last keyframes.
  const uint64_t published_before_join =
      early.with([](const VoxelMirror& m, const auto&) { return m.last_sequence(); });
  // More than the history holds, so the late reader gets a cut-off history.
  ASSERT_GT(published_before_join, static_cast<uint64_t>(2 * kSnapshotEvery)) << mapper.output();

  // The late viewer: only the history is left for it.
  UpdateReader late(domain_);
  ASSERT_TRUE(late.error().empty()) << late.error();
  const auto deadline = Clock::now() + 30s;
  while (Clock::now() < deadline &&
         !late.with([](const VoxelMirror& m, const auto&) { return m.in_sync(); }))
    std::this_thread::sleep_for(50ms);
  const uint64_t published_before_stop =
      early.with([](const VoxelMirror& m, const auto&) { return m.last_sequence(); });

  // Stopped at once: whatever the worker still integrates must reach both
  // readers with the final publication.
  mapper.signal(SIGTERM);
  ASSERT_EQ(mapper.wait(120s), 0) << mapper.output();
  // map_server waited for the readers' acknowledgments before leaving.
  early.settle(1s, 10s);
  late.settle(1s, 10s);

  double resolution = 0.0;
  size_t nodes = 0;
  const std::vector<uint64_t> saved = saved_leaves(&resolution, &nodes);
  ASSERT_GT(saved.size(), 1000u);

  Sizes snapshots, deltas;
  early.with([&](const VoxelMirror& m, const std::vector<UpdateReader::Seen>& seen) {
    EXPECT_TRUE(m.in_sync());
    EXPECT_EQ(m.resolution(), resolution);
    EXPECT_TRUE(m.voxels() == saved) << m.voxels().size() << " voxels vs " << saved.size();
    EXPECT_EQ(m.counters().gaps, 0u);
    EXPECT_EQ(m.counters().refused, 0u);
    EXPECT_EQ(m.counters().ignored, 0u);  // present from the very first one
    ASSERT_FALSE(seen.empty());
    EXPECT_EQ(seen.front().sequence, 1u);
    EXPECT_EQ(seen.front().kind, MapUpdateKind::kSnapshot);
    for (size_t i = 0; i < seen.size(); ++i) {
      EXPECT_EQ(seen[i].sequence, i + 1);  // every publication, in order
      EXPECT_EQ(seen[i].kind == MapUpdateKind::kSnapshot, i % kSnapshotEvery == 0) << i;
      Sizes& s = seen[i].kind == MapUpdateKind::kSnapshot ? snapshots : deltas;
      ++s.n;
      s.bytes += seen[i].bytes;
      s.max_bytes = std::max(s.max_bytes, seen[i].bytes);
      s.keys += seen[i].added + seen[i].removed;
    }
    std::printf(
        "early viewer: %zu updates (%zu before the late one joined, %zu before SIGTERM), final "
        "map version %llu, %zu voxels\n",
        seen.size(), static_cast<size_t>(published_before_join),
        static_cast<size_t>(published_before_stop), static_cast<unsigned long long>(m.version()),
        m.voxels().size());
  });
  late.with([&](const VoxelMirror& m, const std::vector<UpdateReader::Seen>& seen) {
    EXPECT_TRUE(m.in_sync());
    EXPECT_TRUE(m.voxels() == saved) << m.voxels().size() << " voxels vs " << saved.size();
    EXPECT_EQ(m.counters().refused, 0u);
    EXPECT_EQ(m.counters().gaps, 0u);
    ASSERT_FALSE(seen.empty());
    EXPECT_GT(seen.front().sequence, 1u);
    // Everything before its first snapshot is skipped, and that snapshot
    // is a reset: the late viewer starts from a whole map.
    const auto first = std::find_if(seen.begin(), seen.end(), [](const UpdateReader::Seen& s) {
      return s.outcome == VoxelChange::kApplied;
    });
    ASSERT_NE(first, seen.end());
    EXPECT_EQ(first->kind, MapUpdateKind::kSnapshot);
    EXPECT_TRUE(first->reset);
    for (auto it = seen.begin(); it != first; ++it) EXPECT_EQ(it->outcome, VoxelChange::kIgnored);
    std::printf(
        "late viewer: history from publication %llu, %zu ignored, first snapshot %llu, "
        "then %llu deltas applied\n",
        static_cast<unsigned long long>(seen.front().sequence),
        static_cast<size_t>(first - seen.begin()), static_cast<unsigned long long>(first->sequence),
        static_cast<unsigned long long>(m.counters().deltas));
  });
  EXPECT_EQ(early.wire_refused() + late.wire_refused(), 0u);

  // Cost on the server's side for a map of this size: the leaves of the
  // final tree, sorted, and a diff against a set 10 % smaller.
  std::unique_ptr<octomap::AbstractOcTree> file(octomap::AbstractOcTree::read(path("map.ot")));
  const auto* tree = dynamic_cast<const octomap::OcTree*>(file.get());
  ASSERT_NE(tree, nullptr);
  std::vector<uint64_t> older;
  for (size_t i = 0; i < saved.size(); ++i)
    if (i % 10 != 3) older.push_back(saved[i]);
  const int reps = 20;
  const auto t0 = Clock::now();
  size_t sink = 0;
  for (int i = 0; i < reps; ++i) {
    const std::vector<uint64_t> leaves = map::occupied_leaves(*tree);
    sink += map::diff_voxels(older, leaves).added.size();
  }
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count() / reps;
  EXPECT_EQ(sink, static_cast<size_t>(reps) * (saved.size() - older.size()));
  std::printf("occupied_leaves + diff: %.2f ms per publication (%zu voxels, %zu tree nodes)\n", ms,
              saved.size(), nodes);
  std::printf(
      "snapshots: %zu, mean %.0f B (max %zu B, %.0f keys); deltas: %zu, mean %.0f B "
      "(max %zu B, %.1f keys); delta/snapshot %.3f\n",
      snapshots.n, snapshots.mean_bytes(), snapshots.max_bytes, snapshots.mean_keys(), deltas.n,
      deltas.mean_bytes(), deltas.max_bytes, deltas.mean_keys(),
      snapshots.n ? deltas.mean_bytes() / snapshots.mean_bytes() : 0.0);
  // The server's own account (read_tree + sort + diff, per publication).
  std::istringstream log(mapper.output());
  for (std::string line; std::getline(log, line);)
    if (line.rfind("map/updates:", 0) == 0) std::printf("map_server: %s\n", line.c_str());
  EXPECT_NE(mapper.output().find("map/updates: "), std::string::npos);
}

// Stopped in the middle of the run: the last publication must still carry
// the map that is saved, keyframes integrated during the shutdown included.
TEST_F(MapUpdates, StopDuringTheRunPublishesTheMapThatIsSaved) {
  RGBD_REQUIRE_DATA(kFr1);
  UpdateReader reader(domain_);
  ASSERT_TRUE(reader.error().empty()) << reader.error();
  // A long period: the map surely changed since the last periodic update.
  start(1.0);
  start_pipeline();
  const auto deadline = Clock::now() + 120s;
  while (Clock::now() < deadline && !reader.with([](const VoxelMirror& m, const auto&) {
    return m.last_sequence() >= 3 && m.voxels().size() > 1000;
  }))
    std::this_thread::sleep_for(50ms);
  // Into the period, so that keyframes (about 3 a second) came after the
  // last periodic publication and only the final one can carry them.
  std::this_thread::sleep_for(600ms);
  const uint64_t before_stop =
      reader.with([](const VoxelMirror& m, const auto&) { return m.last_sequence(); });
  ASSERT_GE(before_stop, 3u) << mapper_->output();
  ASSERT_TRUE(agent_->running()) << "the run ended before the stop";

  mapper_->signal(SIGTERM);
  ASSERT_EQ(mapper_->wait(120s), 0) << mapper_->output();
  reader.settle(1s, 10s);
  double resolution = 0.0;
  size_t nodes = 0;
  const std::vector<uint64_t> saved = saved_leaves(&resolution, &nodes);
  ASSERT_GT(saved.size(), 1000u);
  reader.with([&](const VoxelMirror& m, const auto&) {
    EXPECT_TRUE(m.in_sync());
    EXPECT_TRUE(m.voxels() == saved) << m.voxels().size() << " voxels vs " << saved.size();
    EXPECT_EQ(m.counters().gaps + m.counters().refused, 0u);
    std::printf("stopped after publication %llu, last publication %llu, %zu voxels\n",
                static_cast<unsigned long long>(before_stop),
                static_cast<unsigned long long>(m.last_sequence()), m.voxels().size());
    return 0;
  });
  // The agent and the SLAM server lose their map server; TearDown ends them.
}

}  // namespace
}  // namespace rgbd

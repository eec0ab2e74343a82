// OccupancyMap::resume: a map server killed and restarted goes on from its
// last autosave without integrating a keyframe twice, and follows graphs
// exactly as a map that never stopped.

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "map_test_scene.hpp"

namespace rgbd::map {
namespace {

namespace fs = std::filesystem;
using test::desk_scene;
using test::map_with;
using test::translated;

std::vector<uint8_t> full_bytes(const OccupancyMap& map) {
  auto bytes = map.map_bytes(MapFormat::kFull);
  EXPECT_TRUE(bytes.ok()) << bytes.error();
  return bytes.ok() ? bytes->bytes : std::vector<uint8_t>{};
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

class MapResume : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("map_resume_test." + std::to_string(::getpid()) + "." +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    config_ = test::test_config();
    config_.autosave.path = (dir_ / "auto.ot").string();
    // Long enough that only the save at destruction happens in a test.
    config_.autosave.period_s = 3600.0;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string state_path() const { return OccupancyMap::resume_state_path(config_.autosave.path); }

  // A map of the first n desk keyframes that is then "killed": its
  // destructor autosaves, as the periodic autosave would have. Returns the
  // bytes and version it had.
  std::pair<std::vector<uint8_t>, MapVersion> run_and_stop(size_t n) {
    auto map = map_with(n, config_);
    std::pair<std::vector<uint8_t>, MapVersion> saved{full_bytes(*map), map->version()};
    map.reset();
    EXPECT_TRUE(fs::exists(state_path()));
    EXPECT_TRUE(fs::exists(config_.autosave.path));
    return saved;
  }

  void check_graph_without_every_cloud(bool graph_after_the_deadline);

  fs::path dir_;
  MapConfig config_;
};

TEST_F(MapResume, TheResumedMapIsTheSavedOneAndNoKeyframeIsIntegratedTwice) {
  const auto [saved, saved_version] = run_and_stop(3);

  OccupancyMap map(config_);
  const Status resumed = map.resume(state_path());
  ASSERT_TRUE(resumed.ok()) << resumed.error();
  // Answers come from the saved tree before any keyframe is back.
  EXPECT_TRUE(full_bytes(map) == saved);
  EXPECT_GT(map.version().map_version, saved_version.map_version);
  EXPECT_EQ(map.stats().keyframes_awaiting, 3u);
  EXPECT_EQ(map.stats().keyframes, 3u);

  // The keyframe history brings all keyframes again, plus a new one.
  for (size_t k = 0; k < 4; ++k) ASSERT_TRUE(map.insert_keyframe(desk_scene().keyframes[k]).ok());
  ASSERT_TRUE(map.wait_idle());
  const MapStats s = map.stats();
  EXPECT_EQ(s.keyframes_restored, 3u);
  EXPECT_EQ(s.keyframes_integrated, 1u);
  EXPECT_EQ(s.keyframes_awaiting, 0u);
  EXPECT_EQ(s.keyframes, 4u);
  EXPECT_FALSE(map.insert_keyframe(desk_scene().keyframes[0]).ok()) << "a third time";
  // Exactly the map that never stopped.
  auto reference = map_with(4, test::test_config());
  EXPECT_TRUE(full_bytes(map) == full_bytes(*reference));
}

TEST_F(MapResume, AGraphWaitsForTheRestoredCloudsAndThenMatchesAFreshMap) {
  run_and_stop(3);
  const auto& scene = desk_scene();
  const Pose moved = translated(scene.keyframes[1].T_world_cam, {0.1, -0.05, 0.0});
  GraphRecord graph;
  graph.version = 7;
  graph.keyframes = {{1, 0, scene.keyframes[0].T_world_cam},
                     {2, 0, moved},
                     {3, 0, scene.keyframes[2].T_world_cam}};

  OccupancyMap map(config_);
  ASSERT_TRUE(map.resume(state_path()).ok());
  // The graph comes before the keyframes (history order across topics is
  // not defined): re-integrating now would lose all three keyframes.
  ASSERT_TRUE(map.apply_graph(graph).ok());
  for (size_t k = 0; k < 3; ++k) ASSERT_TRUE(map.insert_keyframe(scene.keyframes[k]).ok());
  ASSERT_TRUE(map.wait_idle());
  EXPECT_EQ(map.stats().reintegrations_completed, 1u);
  EXPECT_EQ(map.stats().keyframes_integrated, 0u);
  EXPECT_EQ(map.version().graph_version, 7u);

  auto reference =
      map_with(3, test::test_config(),
               {scene.keyframes[0].T_world_cam, moved, scene.keyframes[2].T_world_cam});
  EXPECT_TRUE(full_bytes(map) == full_bytes(*reference));
}

// Keyframes 1-3 resumed, only the clouds of 1 and 2 come back; a graph that
// moves 2 comes before or after the wait for the clouds has ended.
void MapResume::check_graph_without_every_cloud(bool graph_after_the_deadline) {
  run_and_stop(3);
  config_.autosave.resume_wait_s = 0.3;
  const auto& scene = desk_scene();
  const Pose moved = translated(scene.keyframes[1].T_world_cam, {0.0, 0.2, 0.1});
  GraphRecord graph;
  graph.version = 2;
  graph.keyframes = {{1, 0, scene.keyframes[0].T_world_cam}, {2, 0, moved}};

  OccupancyMap map(config_);
  ASSERT_TRUE(map.resume(state_path()).ok());
  // Keyframe 3 is not in the history any more. (The clouds go in first so
  // that a slow machine cannot pass the deadline before they are back.)
  for (size_t k = 0; k < 2; ++k) ASSERT_TRUE(map.insert_keyframe(scene.keyframes[k]).ok());
  ASSERT_TRUE(map.wait_idle());
  if (graph_after_the_deadline) std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_TRUE(map.apply_graph(graph).ok());
  ASSERT_TRUE(map.wait_idle(10.0));
  const MapStats s = map.stats();
  EXPECT_EQ(s.keyframes_restored, 2u);
  EXPECT_EQ(s.keyframes_restored_missing, 1u);
  EXPECT_EQ(s.keyframes, 2u);
  EXPECT_EQ(s.reintegrations_completed, 1u);
  auto reference = map_with(2, test::test_config(), {scene.keyframes[0].T_world_cam, moved});
  EXPECT_TRUE(full_bytes(map) == full_bytes(*reference));
}

TEST_F(MapResume, AGraphStopsWaitingForCloudsThatNeverComeBack) {
  check_graph_without_every_cloud(false);
}

// Found under ThreadSanitizer (slow enough to pass the deadline): a graph
// after the deadline skipped the count and kept keyframe 3 in the map.
TEST_F(MapResume, AGraphAfterTheDeadlineAlsoDropsTheKeyframesThatNeverCameBack) {
  check_graph_without_every_cloud(true);
}

TEST_F(MapResume, AResumedMapAutosavesWhatItResumedAndWhatCameAfter) {
  run_and_stop(2);
  {
    OccupancyMap map(config_);
    ASSERT_TRUE(map.resume(state_path()).ok());
    // Only keyframe 3 comes (the others' clouds are still awaited).
    ASSERT_TRUE(map.insert_keyframe(desk_scene().keyframes[2]).ok());
    ASSERT_TRUE(map.wait_idle());
  }
  // A second crash and restart: 1 and 2 still count as integrated, 3 too.
  OccupancyMap map(config_);
  ASSERT_TRUE(map.resume(state_path()).ok());
  EXPECT_EQ(map.stats().keyframes_awaiting, 3u);
  for (size_t k = 0; k < 3; ++k) ASSERT_TRUE(map.insert_keyframe(desk_scene().keyframes[k]).ok());
  ASSERT_TRUE(map.wait_idle());
  EXPECT_EQ(map.stats().keyframes_integrated, 0u);
  auto reference = map_with(3, test::test_config());
  EXPECT_TRUE(full_bytes(map) == full_bytes(*reference));
}

TEST_F(MapResume, ALoadedBaseIsKeptUnderTheResumedKeyframes) {
  auto base_map = map_with(1, test::test_config());
  const std::string base_file = (dir_ / "base.ot").string();
  ASSERT_TRUE(base_map->save(base_file).ok());
  {
    OccupancyMap map(config_);
    ASSERT_TRUE(map.load(base_file).ok());
    ASSERT_TRUE(map.insert_keyframe(desk_scene().keyframes[1]).ok());
    ASSERT_TRUE(map.wait_idle());
  }
  OccupancyMap map(config_);
  ASSERT_TRUE(map.resume(state_path()).ok());
  EXPECT_TRUE(map.stats().has_loaded_base);
  ASSERT_TRUE(map.insert_keyframe(desk_scene().keyframes[1]).ok());
  ASSERT_TRUE(map.wait_idle());
  // A re-integration starts from the base, as in the map that loaded it.
  const Pose moved = translated(desk_scene().keyframes[1].T_world_cam, {0.1, 0.0, 0.0});
  GraphRecord graph;
  graph.version = 1;
  graph.keyframes = {{2, 0, moved}};
  ASSERT_TRUE(map.apply_graph(graph).ok());
  ASSERT_TRUE(map.wait_idle());
  EXPECT_EQ(map.stats().reintegrations_completed, 1u);
  OccupancyMap reference(test::test_config());
  ASSERT_TRUE(reference.load(base_file).ok());
  KeyframeRecord second = desk_scene().keyframes[1];
  second.T_world_cam = moved;
  ASSERT_TRUE(reference.insert_keyframe(second).ok());
  ASSERT_TRUE(reference.wait_idle());
  EXPECT_TRUE(full_bytes(map) == full_bytes(reference));
}

TEST_F(MapResume, RefusesForeignTruncatedAndCorruptStatesAndKeepsTheMap) {
  run_and_stop(2);
  const std::string good = read_file(state_path());
  ASSERT_GT(good.size(), 100u);
  const std::string bad = (dir_ / "bad.state").string();
  OccupancyMap map(config_);
  const auto refused = [&](const std::string& bytes) {
    write_file(bad, bytes);
    const Status s = map.resume(bad);
    return s.ok() ? std::string() : s.error();
  };
  EXPECT_NE(refused("").find("magic"), std::string::npos);
  EXPECT_NE(refused(read_file(config_.autosave.path)).find("magic"), std::string::npos);
  for (size_t cut = 1; cut < good.size(); cut += std::max<size_t>(1, good.size() / 97))
    EXPECT_FALSE(refused(good.substr(0, cut)).empty()) << "cut at " << cut;
  for (size_t at = 8; at < good.size(); at += std::max<size_t>(1, good.size() / 89)) {
    std::string flipped = good;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x5A);
    EXPECT_NE(refused(flipped).find("checksum"), std::string::npos) << "byte " << at;
  }
  EXPECT_EQ(map.version().map_version, 0u);
  EXPECT_EQ(map.stats().tree_nodes, 0u) << "the map was left as it was (empty)";

  MapConfig finer = config_;
  finer.tree.resolution_m = 0.02;
  OccupancyMap other(finer);
  const Status s = other.resume(state_path());
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("resolution"), std::string::npos) << s.error();
  const Status missing = map.resume((dir_ / "none.state").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("cannot open"), std::string::npos) << missing.error();
}

}  // namespace
}  // namespace rgbd::map

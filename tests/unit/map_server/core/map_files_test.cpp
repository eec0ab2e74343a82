#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "map_test_scene.hpp"

namespace rgbd::map {
namespace {

namespace fs = std::filesystem;
using test::desk_scene;
using test::map_with;
using test::test_config;

class MapFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("map_files_test." + std::to_string(::getpid()) + "." +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // Points spread over the room and its surroundings.
  static PointsQuery probe_points() {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> x(-3.0, 3.0), y(-2.5, 3.3), z(-0.2, 2.8);
    PointsQuery q;
    for (int i = 0; i < 4000; ++i) q.points.emplace_back(x(rng), y(rng), z(rng));
    for (const auto& p : test::surface_points(0, 41)) q.points.push_back(p);
    return q;
  }

  fs::path dir_;
};

TEST_F(MapFiles, SaveAndLoadGiveTheSameOccupancy) {
  auto map = map_with(2, test_config());
  ASSERT_TRUE(map->save(path("desk.bt")).ok());
  ASSERT_TRUE(map->save(path("desk.ot")).ok());
  for (const auto& entry : fs::directory_iterator(dir_))
    EXPECT_EQ(entry.path().string().find(".tmp"), std::string::npos) << entry.path();

  const PointsQuery probes = probe_points();
  auto expected = map->query_points(probes);
  ASSERT_TRUE(expected.ok());
  size_t known = 0;
  for (const auto& p : expected->points) known += p.state != Occupancy::kUnknown;
  ASSERT_GT(known, 300u);

  for (const char* name : {"desk.bt", "desk.ot"}) {
    OccupancyMap loaded(test_config());
    const Status s = loaded.load(path(name));
    ASSERT_TRUE(s.ok()) << s.error();
    auto got = loaded.query_points(probes);
    ASSERT_TRUE(got.ok());
    for (size_t i = 0; i < probes.points.size(); ++i) {
      ASSERT_EQ(got->points[i].state, expected->points[i].state) << name << " point " << i;
      // .ot keeps the log-odds; .bt keeps occupied / free only.
      if (std::string(name) == "desk.ot") {
        EXPECT_FLOAT_EQ(got->points[i].probability, expected->points[i].probability);
      }
    }
    // A file holds no keyframes and no graph: versions start afresh.
    EXPECT_EQ(got->version.map_version, 1u);
    EXPECT_EQ(got->version.graph_version, 0u);
    const MapStats stats = loaded.stats();
    EXPECT_EQ(stats.keyframes, 0u);
    EXPECT_TRUE(stats.has_loaded_base);
  }
}

TEST_F(MapFiles, ALoadedMapResumesUnderNewKeyframesAndReintegrations) {
  const auto& scene = desk_scene();
  auto first = map_with(1, test_config());
  ASSERT_TRUE(first->save(path("first.ot")).ok());

  OccupancyMap resumed(test_config());
  ASSERT_TRUE(resumed.load(path("first.ot")).ok());
  ASSERT_TRUE(resumed.insert_keyframe(scene.keyframes[1]).ok());
  ASSERT_TRUE(resumed.wait_idle());
  EXPECT_EQ(resumed.version().map_version, 2u);
  // The same as integrating both keyframes in one run.
  auto both = map_with(2, test_config());
  auto a = resumed.map_bytes(MapFormat::kFull);
  auto b = both->map_bytes(MapFormat::kFull);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(a->bytes == b->bytes);

  // Moving the new keyframe re-integrates it over the loaded tree, which stays.
  GraphRecord g;
  g.version = 1;
  g.keyframes = {{2, 0, test::translated(scene.keyframes[1].T_world_cam, {0, 0, 0.2})}};
  ASSERT_TRUE(resumed.apply_graph(g).ok());
  ASSERT_TRUE(resumed.wait_idle());
  EXPECT_EQ(resumed.stats().reintegrations_completed, 1u);
  PointsQuery seen_by_first;
  seen_by_first.points = test::surface_points(0);
  auto still = resumed.query_points(seen_by_first);
  ASSERT_TRUE(still.ok());
  EXPECT_GT(test::fraction(*still, Occupancy::kOccupied), 0.8);
}

TEST_F(MapFiles, OctoMapToolsReadTheSavedFiles) {
  if (std::system(
          "command -v convert_octree >/dev/null && command -v compare_octrees >/dev/null") != 0)
    GTEST_SKIP() << "octomap-tools (convert_octree, compare_octrees) not installed";
  auto map = map_with(2, test_config());
  ASSERT_TRUE(map->save(path("desk.bt")).ok());
  ASSERT_TRUE(map->save(path("desk.ot")).ok());
  const std::string quiet = " >" + path("tools.log") + " 2>&1";
  // OctoMap's own reader takes the .bt (and writes it out as .ot) ...
  EXPECT_EQ(std::system(
                ("convert_octree " + path("desk.bt") + " " + path("converted.ot") + quiet).c_str()),
            0);
  ASSERT_TRUE(fs::exists(path("converted.ot")));
  // ... and compares it with our .ot (both are read by AbstractOcTree::read).
  EXPECT_EQ(
      std::system(
          ("compare_octrees " + path("desk.ot") + " " + path("converted.ot") + quiet).c_str()),
      0);
  // What the tool wrote loads back with the same occupancy.
  OccupancyMap loaded(test_config());
  const Status s = loaded.load(path("converted.ot"));
  ASSERT_TRUE(s.ok()) << s.error();
  const PointsQuery probes = probe_points();
  auto expected = map->query_points(probes);
  auto got = loaded.query_points(probes);
  ASSERT_TRUE(expected.ok() && got.ok());
  for (size_t i = 0; i < probes.points.size(); ++i)
    ASSERT_EQ(got->points[i].state, expected->points[i].state) << "point " << i;
}

TEST_F(MapFiles, BadFilesAndPathsFailWithTheReason) {
  OccupancyMap map(test_config());
  EXPECT_FALSE(map.save(path("map.png")).ok());
  const Status no_dir = map.save(path("missing/dir/map.bt"));
  ASSERT_FALSE(no_dir.ok());
  EXPECT_NE(no_dir.error().find("missing"), std::string::npos) << no_dir.error();

  EXPECT_FALSE(map.load(path("absent.bt")).ok());
  std::ofstream(path("garbage.bt")) << "not an octree at all\n";
  std::ofstream(path("garbage.ot"))
      << "# Octomap OcTree file\nid Nonsense\nsize 3\nres 0.05\ndata\n";
  EXPECT_FALSE(map.load(path("garbage.bt")).ok());
  EXPECT_FALSE(map.load(path("garbage.ot")).ok());
  // A header whose "data" line ends the file without a newline (found by
  // fuzz_map_state: the data offset was read past the end).
  for (const char* name : {"headless.ot", "headless.bt"}) {
    std::ofstream(path(name)) << (std::string(name) == "headless.ot"
                                      ? "# Octomap OcTree file\nid OcTree\nsize 1\nres 0.05\ndata"
                                      : "# Octomap OcTree binary file\nid OcTree\nsize 1\nres "
                                        "0.05\ndata");
    const Status s = map.load(path(name));
    ASSERT_FALSE(s.ok()) << name;
    EXPECT_NE(s.error().find("nothing after"), std::string::npos) << s.error();
  }

  // Truncated files of a real map.
  auto desk = map_with(1, test_config());
  for (const char* name : {"desk.bt", "desk.ot"}) {
    ASSERT_TRUE(desk->save(path(name)).ok());
    const auto size = fs::file_size(path(name));
    fs::resize_file(path(name), size / 2);
    const Status s = map.load(path(name));
    EXPECT_FALSE(s.ok()) << name;
  }
  // Corrupt data behind a good header: every child flag set (OctoMap's own
  // reader would recurse past the tree's depth).
  for (const char* name : {"desk.bt", "desk.ot"}) {
    ASSERT_TRUE(desk->save(path(name)).ok());
    std::string bytes;
    {
      std::ifstream in(path(name), std::ios::binary);
      bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    const size_t data = bytes.find("\ndata\n") + 6;
    for (size_t i = data; i < bytes.size(); ++i) bytes[i] = static_cast<char>(0xff);
    std::ofstream(path(name), std::ios::binary | std::ios::trunc) << bytes;
    const Status s = map.load(path(name));
    ASSERT_FALSE(s.ok()) << name;
    EXPECT_NE(s.error().find("corrupt"), std::string::npos) << s.error();
  }
  // Another resolution than the configured one.
  MapConfig fine = test_config();
  fine.tree.resolution_m = 0.1;
  auto coarse = map_with(1, fine);
  ASSERT_TRUE(coarse->save(path("coarse.bt")).ok());
  const Status res = map.load(path("coarse.bt"));
  ASSERT_FALSE(res.ok());
  EXPECT_NE(res.error().find("resolution"), std::string::npos) << res.error();
  // Nothing was loaded.
  EXPECT_EQ(map.version().map_version, 0u);
}

TEST_F(MapFiles, AutosaveWritesTheMapPeriodically) {
  MapConfig config = test_config();
  config.autosave.path = path("auto.bt");
  config.autosave.period_s = 0.05;
  {
    OccupancyMap map(config);
    ASSERT_TRUE(map.insert_keyframe(desk_scene().keyframes[0]).ok());
    ASSERT_TRUE(map.wait_idle());
    for (int i = 0; i < 100 && map.stats().saves == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_GE(map.stats().saves, 1u);
    EXPECT_TRUE(fs::exists(path("auto.bt")));
  }
  OccupancyMap loaded(test_config());
  EXPECT_TRUE(loaded.load(path("auto.bt")).ok());
}

}  // namespace
}  // namespace rgbd::map

// The whole chain as real processes on a private domain: sensor_agent ->
// slam_server --dds -> map_server, with a planner asking questions through
// the planner client library and keeping a local occupancy mirror of
// map/updates; then the map server is restarted from its saved map.

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <thread>

#include "clients/planner/occupancy_mirror.hpp"
#include "clients/planner/planner_client.hpp"
#include "map_server/core/occupancy_map.hpp"
#include "tests/process_util.hpp"
#include "tests/test_data.hpp"
#include "tests/unit/map_server/core/planner_probe.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

RayQuery ray_query(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                   double max_range_m = 0.0) {
  RayQuery q;
  q.origin = origin;
  q.direction = direction;
  q.max_range_m = max_range_m;
  return q;
}

BoxQuery box_query(const Eigen::Vector3d& min, const Eigen::Vector3d& max, bool centres = false,
                   size_t max_centres = 0) {
  BoxQuery q;
  q.min = min;
  q.max = max;
  q.want_occupied_centres = centres;
  q.max_centres = max_centres;
  return q;
}

PointsQuery points_query(std::vector<Eigen::Vector3d> points) {
  PointsQuery q;
  q.points = std::move(points);
  return q;
}

// Over [min.x, max.x) x [min.y, max.y), voxels with z in [min.z, max.z].
ElevationQuery elevation_query(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                               double cell_size_m) {
  ElevationQuery q;
  q.min_xy = min.head<2>();
  q.max_xy = max.head<2>();
  q.z_min = min.z();
  q.z_max = max.z();
  q.cell_size_m = cell_size_m;
  return q;
}

const std::string kBin = RGBD_BIN_DIR;
const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
const std::string kFr1 = "rgbd_dataset_freiburg1_xyz";

class MapPipeline : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("map_pipeline_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    domain_ = 231;  // this test's own (the others draw from 1..230)
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) std::fprintf(stderr, "shm clean\n");
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::unique_ptr<planner::PlannerClient> client() {
    planner::ClientOptions o;
    o.dds_xml = kXml;
    o.domain = domain_;
    o.timeout = 5s;
    auto c = planner::PlannerClient::connect(o);
    EXPECT_TRUE(c.ok()) << c.error();
    return c.ok() ? std::move(c.value()) : nullptr;
  }
  std::vector<std::string> map_server_args(const std::vector<std::string>& extra) const {
    std::vector<std::string> a = {kBin + "/map_server", "--domain", std::to_string(domain_),
                                  "--dds-xml", kXml};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  fs::path dir_;
  uint32_t domain_ = 0;
};

TEST_F(MapPipeline, Fr1MapAnswersPlannersIsSavedAndResumesAfterARestart) {
  RGBD_REQUIRE_DATA(kFr1);
  const std::string d = std::to_string(domain_);
  test::ChildProcess mapper(map_server_args({"--map-out", path("map.bt")}), path("map.log"));
  test::ChildProcess server({kBin + "/slam_server", "--dds", "--domain", d, "--dds-xml", kXml,
                             "--trajectory", path("trajectory.txt")},
                            path("server.log"));
  test::ChildProcess agent(
      {kBin + "/sensor_agent", "--source", "tum:" + test::data_path(kFr1), "--pace", "reliable",
       "--max-frames", "100", "--domain", d, "--dds-xml", kXml},
      path("agent.log"));
  auto planner = client();
  ASSERT_TRUE(planner);
  ASSERT_TRUE(planner->wait_for_server(30s)) << mapper.output();
  planner::ClientOptions mirror_options;
  mirror_options.dds_xml = kXml;
  mirror_options.domain = domain_;
  auto mirror = planner::OccupancyMirror::connect(mirror_options);
  ASSERT_TRUE(mirror.ok()) << mirror.error();
  // Queries are answered while the map is being built.
  auto early = planner->summary();
  ASSERT_TRUE(early.ok()) << early.error();

  ASSERT_EQ(agent.wait(300s), 0) << agent.output();
  ASSERT_EQ(server.wait(120s), 0) << server.output();
  // slam_server leaves only after every reader acknowledged keyframes and
  // graph; the map then settles once its worker has integrated them.
  auto stats = planner->summary();
  for (int i = 0; i < 100 && stats.ok() && stats->version.graph_version == 0; ++i) {
    std::this_thread::sleep_for(100ms);
    stats = planner->summary();
  }
  ASSERT_TRUE(stats.ok()) << stats.error();
  EXPECT_GE(stats->keyframes, 5u);
  EXPECT_GT(stats->tree_nodes, 1000u);
  EXPECT_GT(stats->version.graph_version, 0u);

  // The scene is about a metre in front of the first camera (z forward):
  // near the camera is free, a ray straight ahead hits the scene.
  auto ray = planner->cast_ray(ray_query({0, 0, 0}, {0, 0, 1}, 4.0));
  ASSERT_TRUE(ray.ok()) << ray.error();
  EXPECT_EQ(ray->outcome, RayOutcome::kHit);
  EXPECT_GT(ray->distance_m, 0.4);
  EXPECT_LT(ray->distance_m, 3.0);
  auto box = planner->query_box(box_query({-1.5, -1.5, 0.0}, {1.5, 1.5, 3.0}, true, 50));
  ASSERT_TRUE(box.ok()) << box.error();
  EXPECT_GT(box->occupied, 100u);
  EXPECT_GT(box->free, 1000u);
  ASSERT_EQ(box->occupied_centres.size(), 50u);
  EXPECT_TRUE(box->centres_truncated);
  const Eigen::Vector3d occupied = box->occupied_centres.front();
  const Eigen::Vector3d free_point(0.0, 0.0, 0.3 * ray->distance_m);
  auto points = planner->query_points(points_query({occupied, free_point, {40.0, 40.0, 40.0}}));
  ASSERT_TRUE(points.ok()) << points.error();
  EXPECT_EQ(points->points[0].state, Occupancy::kOccupied);
  EXPECT_EQ(points->points[1].state, Occupancy::kFree);
  EXPECT_EQ(points->points[2].state, Occupancy::kUnknown);
  auto grid = planner->elevation_grid(elevation_query({-1.0, -1.0, -1.0}, {1.0, 1.0, 3.0}, 0.1));
  ASSERT_TRUE(grid.ok()) << grid.error();
  EXPECT_EQ(grid->cols, 20);
  EXPECT_EQ(grid->rows, 20);
  auto bytes = planner->map_bytes(MapFormat::kBinary);
  ASSERT_TRUE(bytes.ok()) << bytes.error();
  EXPECT_GT(bytes->bytes.size(), 1000u);

  // The planner's local mirror answers point checks as the server does, for
  // the same map version: at occupied voxels (the box's centres) and random
  // points around the scene. The mirror trails the server by one update
  // period (0.5 s); the map settled, so both reach the same version.
  std::vector<Eigen::Vector3d> checks;
  auto centres = planner->query_box(box_query({-1.5, -1.5, 0.0}, {1.5, 1.5, 3.0}, true, 20000));
  ASSERT_TRUE(centres.ok()) << centres.error();
  checks = centres->occupied_centres;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> around(-1.5, 1.5), height(0.0, 3.0);
  for (int i = 0; i < 20000; ++i) checks.emplace_back(around(rng), around(rng), height(rng));
  Result<planner::OccupiedAnswer> local_answer = Result<planner::OccupiedAnswer>::failure("");
  Result<PointsAnswer> server_answer = Result<PointsAnswer>::failure("");
  const auto same_deadline = std::chrono::steady_clock::now() + 60s;
  for (;;) {
    server_answer = planner->query_points(points_query(checks));
    ASSERT_TRUE(server_answer.ok()) << server_answer.error();
    ASSERT_TRUE((*mirror)->wait_for_version(server_answer->version.map_version, 30s))
        << "waited 30 s for the mirror to reach map version " << server_answer->version.map_version
        << " (it holds " << (*mirror)->version().map_version << ")";
    local_answer = (*mirror)->occupied(checks);
    ASSERT_TRUE(local_answer.ok()) << local_answer.error();
    if (local_answer->version.map_version == server_answer->version.map_version) break;
    ASSERT_LT(std::chrono::steady_clock::now(), same_deadline)
        << "waited 60 s for the server and the mirror to hold the same map version";
  }
  size_t occupied_points = 0, differ = 0;
  for (size_t i = 0; i < checks.size(); ++i) {
    const bool server_occupied = server_answer->points[i].state == Occupancy::kOccupied;
    occupied_points += server_occupied ? 1 : 0;
    differ += server_occupied != (local_answer->occupied[i] != 0) ? 1 : 0;
  }
  EXPECT_EQ(differ, 0u) << "of " << checks.size() << " points at map version "
                        << server_answer->version.map_version;
  EXPECT_GT(occupied_points, 100u);
  EXPECT_EQ((*mirror)->counters().updates_refused, 0u);

  // Bad requests get an error reply, and the server goes on answering.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(planner->query_points(points_query({{nan, 0, 0}})).ok());
  EXPECT_FALSE(planner->query_box(box_query({1, 1, 1}, {0, 0, 0})).ok());
  EXPECT_FALSE(planner->elevation_grid(elevation_query({-1e4, -1e4, 0}, {1e4, 1e4, 1}, 0.01)).ok());
  EXPECT_FALSE(planner->cast_ray(ray_query({0, 0, 0}, {0, 0, 0})).ok());
  auto escape = planner->save("../escape.bt");
  ASSERT_FALSE(escape.ok());
  EXPECT_NE(escape.error().find("file name"), std::string::npos) << escape.error();
  auto saved = planner->save("on_request.bt");
  ASSERT_TRUE(saved.ok()) << saved.error();
  EXPECT_TRUE(fs::exists(path("on_request.bt")));
  EXPECT_GE(planner->counters().errors, 5u);
  EXPECT_EQ(planner->counters().timeouts, 0u);

  mapper.signal(SIGTERM);
  ASSERT_EQ(mapper.wait(120s), 0) << mapper.output();
  ASSERT_TRUE(fs::exists(path("map.bt")));
  ASSERT_TRUE(fs::exists(path("map.ot")));
  // OctoMap's own tools read what we wrote.
  const std::string convert =
      "convert_octree " + path("map.bt") + " " + path("converted.ot") + " >/dev/null 2>&1";
  EXPECT_EQ(std::system(convert.c_str()), 0);

  // A restarted map server resumes from the saved map.
  test::ChildProcess resumed(map_server_args({"--load", path("map.ot")}), path("resumed.log"));
  auto second = client();
  ASSERT_TRUE(second && second->wait_for_server(30s)) << resumed.output();
  auto again = second->query_points(points_query({occupied, free_point}));
  ASSERT_TRUE(again.ok()) << again.error();
  EXPECT_EQ(again->points[0].state, Occupancy::kOccupied);
  EXPECT_EQ(again->points[1].state, Occupancy::kFree);

  // The same planner code on the same map, in process and against the
  // server process, makes the same plan (both loaded map.ot with the default
  // configuration).
  map::OccupancyMap local(map::MapConfig{});
  ASSERT_TRUE(local.load(path("map.ot")).ok());
  ElevationQuery region = elevation_query({-1.0, -1.0, 0.0}, {1.0, 1.0, 3.0}, 0.1);
  const test::Plan in_process = test::plan_footholds(local, region);
  const test::Plan over_dds = test::plan_footholds(*second, region);
  test::expect_same_plan(in_process, over_dds);
  EXPECT_GT(in_process.footholds.size(), 50u);
  resumed.signal(SIGTERM);
  EXPECT_EQ(resumed.wait(60s), 0) << resumed.output();
}

}  // namespace
}  // namespace rgbd

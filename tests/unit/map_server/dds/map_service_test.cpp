// answer_request: the map service's request handler on plain messages (no
// DDS). Correlation ids and versions come back on every reply; every bad
// request is an error reply, never a crash.

#include <cmath>
#include <filesystem>
#include <limits>

#include <gtest/gtest.h>

#include "map_server/dds/map_service.hpp"
#include "tests/unit/map_server/core/map_test_scene.hpp"

namespace rgbd::map {
namespace {

namespace fs = std::filesystem;

const OccupancyMap& desk_map() {
  static const std::unique_ptr<OccupancyMap> map = test::map_with(2, test::test_config());
  return *map;
}

rgbd_msg::MapRequest request(rgbd_msg::MapQueryType type) {
  rgbd_msg::MapRequest r;
  r.client_id("planner-7");
  r.request_id(42);
  r.type(type);
  return r;
}

rgbd_msg::Vec3 vec(double x, double y, double z) {
  rgbd_msg::Vec3 v;
  v.x(x);
  v.y(y);
  v.z(z);
  return v;
}

TEST(MapService, RepliesCarryCorrelationAndVersions) {
  rgbd_msg::MapRequest r = request(rgbd_msg::MAP_QUERY_POINTS);
  r.points().push_back(vec(0, 0, 0));
  r.points().push_back(vec(100, 100, 100));
  ServiceCounters counters;
  const rgbd_msg::MapReply reply = answer_request(desk_map(), r, {}, &counters);
  ASSERT_TRUE(reply.ok()) << reply.error();
  EXPECT_EQ(reply.client_id(), "planner-7");
  EXPECT_EQ(reply.request_id(), 42u);
  EXPECT_EQ(reply.type(), rgbd_msg::MAP_QUERY_POINTS);
  EXPECT_EQ(reply.map_version(), desk_map().version().map_version);
  EXPECT_GT(reply.map_version(), 0u);
  EXPECT_EQ(reply.frame_id(), "map");
  ASSERT_EQ(reply.points().size(), 2u);
  EXPECT_EQ(reply.points()[1].state(), rgbd_msg::OCCUPANCY_UNKNOWN);
  EXPECT_EQ(counters.answered, 1u);
}

TEST(MapService, ElevationReplyIsConsistentWithItsGrid) {
  rgbd_msg::MapRequest r = request(rgbd_msg::MAP_QUERY_ELEVATION);
  r.box_min(vec(-1, -1, -1));
  r.box_max(vec(1, 1, 3));
  r.cell_size(0.1);
  const rgbd_msg::MapReply reply = answer_request(desk_map(), r, {}, nullptr);
  ASSERT_TRUE(reply.ok()) << reply.error();
  const size_t cells = static_cast<size_t>(reply.grid_cols()) * reply.grid_rows();
  EXPECT_EQ(cells, 400u);
  EXPECT_EQ(reply.elevation().size(), cells);
  EXPECT_EQ(reply.unknown_cells().size(), cells);
  EXPECT_EQ(reply.elevation_bottom().size(), cells);
  EXPECT_EQ(reply.occupied_voxels().size(), cells);
  EXPECT_EQ(reply.top_support().size(), cells);
  EXPECT_DOUBLE_EQ(reply.grid_origin_x(), -0.95);  // cell centres
  size_t occupied = 0;
  for (size_t i = 0; i < cells; ++i) {
    if (reply.unknown_cells()[i]) {
      EXPECT_TRUE(std::isnan(reply.elevation()[i]));
    }
    if (std::isnan(reply.elevation()[i])) {
      EXPECT_TRUE(std::isnan(reply.elevation_bottom()[i])) << i;
      EXPECT_EQ(reply.occupied_voxels()[i], 0u) << i;
      continue;
    }
    ++occupied;
    EXPECT_LT(reply.elevation_bottom()[i], reply.elevation()[i]) << i;
    EXPECT_GE(reply.occupied_voxels()[i], 1u) << i;
    EXPECT_GE(reply.top_support()[i], 1u) << i;
    EXPECT_LE(reply.top_support()[i], reply.occupied_voxels()[i]) << i;
  }
  EXPECT_GT(occupied, 50u);
}

TEST(MapService, StepHeightIsAnsweredOnTheElevationGridOfItsRegion) {
  rgbd_msg::MapRequest r = request(rgbd_msg::MAP_QUERY_STEP_HEIGHT);
  r.box_min(vec(-1, 0.3, -0.2));
  r.box_max(vec(0, 1.5, 1.2));
  r.cell_size(0.1);
  ServiceCounters counters;
  const rgbd_msg::MapReply reply = answer_request(desk_map(), r, {}, &counters);
  ASSERT_TRUE(reply.ok()) << reply.error();
  EXPECT_EQ(reply.type(), rgbd_msg::MAP_QUERY_STEP_HEIGHT);
  EXPECT_EQ(reply.frame_id(), "map");
  StepHeightQuery q;
  q.min_xy = {-1, 0.3};
  q.max_xy = {0, 1.5};
  q.cell_size_m = 0.1;
  q.z_min = -0.2;
  q.z_max = 1.2;
  auto expected = desk_map().step_height(q);
  ASSERT_TRUE(expected.ok()) << expected.error();
  // From the floor in front of the desk up to its top, at least.
  ASSERT_TRUE(expected->found);
  EXPECT_GT(expected->step_m, 0.5);
  EXPECT_TRUE(reply.step_found());
  EXPECT_EQ(reply.step_height(), expected->step_m);
  EXPECT_EQ(reply.step_pairs(), expected->pairs_compared);
  EXPECT_EQ(reply.step_low().z(), expected->low.z());
  EXPECT_EQ(reply.step_high().x(), expected->high.x());
  EXPECT_EQ(counters.answered, 1u);

  r.cell_size(0.0);
  const rgbd_msg::MapReply refused = answer_request(desk_map(), r, {}, &counters);
  EXPECT_FALSE(refused.ok());
  EXPECT_EQ(refused.error(), "step-height query: cell_size_m must be finite and > 0");
  EXPECT_EQ(counters.refused["step_height"], 1u);
}

// The fields added with the shared vocabulary reach the map: a ray that
// ignores unknown space, and the map file in either format.
TEST(MapService, IgnoreUnknownAndTheMapFormatTravelInTheRequest) {
  rgbd_msg::MapRequest up = request(rgbd_msg::MAP_QUERY_RAY);
  const Eigen::Vector3d camera = test::desk_scene().keyframes[0].T_world_cam.translation();
  up.origin(vec(camera.x(), camera.y(), camera.z()));
  up.direction(vec(0, 0, 1));
  up.max_range(1.0);
  const rgbd_msg::MapReply stops = answer_request(desk_map(), up, {}, nullptr);
  ASSERT_TRUE(stops.ok()) << stops.error();
  EXPECT_EQ(stops.ray_result(), rgbd_msg::OCCUPANCY_UNKNOWN);
  up.ignore_unknown(true);
  const rgbd_msg::MapReply passes = answer_request(desk_map(), up, {}, nullptr);
  ASSERT_TRUE(passes.ok()) << passes.error();
  EXPECT_EQ(passes.ray_result(), rgbd_msg::OCCUPANCY_FREE);
  EXPECT_DOUBLE_EQ(passes.ray_distance(), 1.0);

  for (const auto& [wire, format] : {std::pair{rgbd_msg::MAP_FORMAT_BINARY, MapFormat::kBinary},
                                     std::pair{rgbd_msg::MAP_FORMAT_FULL, MapFormat::kFull}}) {
    rgbd_msg::MapRequest r = request(rgbd_msg::MAP_QUERY_FULL_MAP);
    r.format(wire);
    const rgbd_msg::MapReply reply = answer_request(desk_map(), r, {}, nullptr);
    ASSERT_TRUE(reply.ok()) << reply.error();
    EXPECT_EQ(reply.octomap_format(), wire);
    auto expected = desk_map().map_bytes(format);
    ASSERT_TRUE(expected.ok());
    EXPECT_EQ(reply.octomap(), expected->bytes);
  }
}

TEST(MapService, BadRequestsGetErrorRepliesAndAreCountedByType) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ServiceCounters counters;
  auto expect_refused = [&](rgbd_msg::MapRequest r, const char* what) {
    const rgbd_msg::MapReply reply = answer_request(desk_map(), r, {}, &counters);
    EXPECT_FALSE(reply.ok()) << what;
    EXPECT_FALSE(reply.error().empty()) << what;
    EXPECT_EQ(reply.request_id(), 42u) << what;
    EXPECT_EQ(reply.frame_id(), "map") << what;  // a refusal names the frame too
  };
  rgbd_msg::MapRequest points = request(rgbd_msg::MAP_QUERY_POINTS);
  points.points().push_back(vec(nan, 0, 0));
  expect_refused(points, "NaN point");
  rgbd_msg::MapRequest box = request(rgbd_msg::MAP_QUERY_BOX);
  box.box_min(vec(1, 1, 1));
  box.box_max(vec(0, 0, 0));
  expect_refused(box, "inverted box");
  rgbd_msg::MapRequest huge = request(rgbd_msg::MAP_QUERY_ELEVATION);
  huge.box_min(vec(-1e4, -1e4, 0));
  huge.box_max(vec(1e4, 1e4, 1));
  huge.cell_size(0.01);
  expect_refused(huge, "huge region");
  rgbd_msg::MapRequest ray = request(rgbd_msg::MAP_QUERY_RAY);
  ray.direction(vec(0, 0, 0));
  expect_refused(ray, "zero direction");
  expect_refused(request(static_cast<rgbd_msg::MapQueryType>(99)), "unknown type");
  rgbd_msg::MapRequest format = request(rgbd_msg::MAP_QUERY_FULL_MAP);
  format.format(static_cast<rgbd_msg::MapFileFormat>(7));
  expect_refused(format, "unknown map format");
  EXPECT_EQ(counters.refused["points"], 1u);
  EXPECT_EQ(counters.refused["box"], 1u);
  EXPECT_EQ(counters.refused["elevation"], 1u);
  EXPECT_EQ(counters.refused["ray"], 1u);
  EXPECT_EQ(counters.refused["unknown"], 1u);
  EXPECT_EQ(counters.refused["full_map"], 1u);
  EXPECT_EQ(counters.answered, 0u);
}

TEST(MapService, SaveWritesOnlyFileNamesInsideTheMapDir) {
  const fs::path dir = fs::temp_directory_path() / ("map_service_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const SaveRules rules{dir.string()};
  for (const char* bad : {"../escape.bt", "/tmp/abs.bt", "sub/dir.bt", "", "..", "map.txt"}) {
    rgbd_msg::MapRequest r = request(rgbd_msg::MAP_QUERY_SAVE);
    r.path(bad);
    const rgbd_msg::MapReply reply = answer_request(desk_map(), r, rules, nullptr);
    EXPECT_FALSE(reply.ok()) << bad;
  }
  rgbd_msg::MapRequest none = request(rgbd_msg::MAP_QUERY_SAVE);
  none.path("map.bt");
  EXPECT_FALSE(answer_request(desk_map(), none, {}, nullptr).ok()) << "no map dir";
  for (const char* good : {"map.bt", "map.ot"}) {
    rgbd_msg::MapRequest r = request(rgbd_msg::MAP_QUERY_SAVE);
    r.path(good);
    const rgbd_msg::MapReply reply = answer_request(desk_map(), r, rules, nullptr);
    ASSERT_TRUE(reply.ok()) << reply.error();
    EXPECT_EQ(reply.saved_path(), (dir / good).string());
    EXPECT_GT(fs::file_size(dir / good), 100u);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rgbd::map

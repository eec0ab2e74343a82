#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "map_test_scene.hpp"

namespace rgbd::map {
namespace {

using test::desk_scene;
using test::map_with;
using test::test_config;

// One map of the desk scene for every query test (read-only).
const OccupancyMap& desk_map() {
  static const std::unique_ptr<OccupancyMap> map = map_with(4, test_config());
  return *map;
}

TEST(MapQueries, RayAlongTheOpticalAxisHitsTheSurfaceAtItsDepth) {
  const auto& scene = desk_scene();
  const Pose& T = scene.keyframes[0].T_world_cam;
  const RgbdFrame& f = scene.frames[0];
  const int u = f.depth.cols / 2, v = f.depth.rows / 2;
  const double depth = f.depth.at<uint16_t>(v, u) / f.depth_units_per_metre;
  ASSERT_GT(depth, 0.5);
  RayQuery q;
  q.origin = T.translation();
  q.direction = T.linear() * scene.camera.backproject(u, v, 1.0);
  q.max_range_m = 4.0;
  auto hit = desk_map().cast_ray(q);
  ASSERT_TRUE(hit.ok()) << hit.error();
  EXPECT_EQ(hit->outcome, RayOutcome::kHit);
  const double range = scene.camera.backproject(u, v, depth).norm();
  EXPECT_NEAR(hit->distance_m, range, 0.1);
  EXPECT_EQ(hit->version.map_version, 4u);

  // Only the direction's orientation counts: a huge but finite one (its
  // plain norm overflows to infinity, found by fuzz_map_request) and a tiny
  // one give the same answer.
  for (const double scale : {1e300, 1e-6}) {
    RayQuery scaled = q;
    scaled.direction *= scale;
    auto same = desk_map().cast_ray(scaled);
    ASSERT_TRUE(same.ok()) << "scale " << scale << ": " << same.error();
    EXPECT_EQ(same->outcome, RayOutcome::kHit) << "scale " << scale;
    EXPECT_NEAR(same->distance_m, hit->distance_m, 1e-9) << "scale " << scale;
  }

  // Short of the surface: free all the way.
  q.max_range_m = range - 0.3;
  auto short_ray = desk_map().cast_ray(q);
  ASSERT_TRUE(short_ray.ok());
  EXPECT_EQ(short_ray->outcome, RayOutcome::kNoHit);
  EXPECT_NEAR(short_ray->distance_m, q.max_range_m, 1e-9);

  // A non-positive range is the map's limit (20 m), in process as on the
  // wire: the surface is found as with 4 m.
  for (const double unset : {0.0, -1.0}) {
    RayQuery limit = q;
    limit.max_range_m = unset;
    auto at_limit = desk_map().cast_ray(limit);
    ASSERT_TRUE(at_limit.ok()) << at_limit.error();
    EXPECT_EQ(at_limit->outcome, RayOutcome::kHit);
    EXPECT_NEAR(at_limit->distance_m, hit->distance_m, 1e-9);
  }

  // Straight up: the ceiling was never in view, the ray runs into unknown
  // space; ignoring unknown voxels it finds nothing within 1 m.
  q.direction = Eigen::Vector3d::UnitZ();
  q.max_range_m = 1.0;
  auto up = desk_map().cast_ray(q);
  ASSERT_TRUE(up.ok());
  EXPECT_EQ(up->outcome, RayOutcome::kUnknown);
  q.ignore_unknown = true;
  auto up_ignoring = desk_map().cast_ray(q);
  ASSERT_TRUE(up_ignoring.ok());
  EXPECT_EQ(up_ignoring->outcome, RayOutcome::kNoHit);

  // From inside unknown space (under the desk).
  RayQuery hidden;
  hidden.origin = {0.0, 1.3, 0.3};
  hidden.direction = {0, 1, 0};
  auto from_hidden = desk_map().cast_ray(hidden);
  ASSERT_TRUE(from_hidden.ok());
  EXPECT_EQ(from_hidden->outcome, RayOutcome::kUnknown);
}

TEST(MapQueries, BoxCountsEveryVoxelOnceAndCapsTheCentres) {
  BoxQuery desk_top;  // a slab through the desk top in front of the boxes
  desk_top.min = {-0.75, 0.72, 0.66};
  desk_top.max = {-0.55, 0.92, 0.76};
  desk_top.want_occupied_centres = true;
  auto a = desk_map().query_box(desk_top);
  ASSERT_TRUE(a.ok()) << a.error();
  EXPECT_EQ(a->resolution_m, 0.05);
  // 0.2 x 0.2 x 0.1 m in 5 cm voxels, aligned to the grid: 4 x 4 x 2 voxels
  // (or one more per axis where an edge falls inside a voxel).
  const uint64_t total = a->occupied + a->free + a->unknown;
  EXPECT_GE(total, 32u);
  EXPECT_LE(total, 5u * 5u * 3u);
  EXPECT_GE(a->occupied, 12u);
  EXPECT_EQ(a->occupied_centres.size(), a->occupied);
  EXPECT_FALSE(a->centres_truncated);
  for (const auto& c : a->occupied_centres) {  // voxels meeting the box
    EXPECT_GE(c.z(), 0.66 - 0.025);
    EXPECT_LE(c.z(), 0.76 + 0.025);
  }
  desk_top.max_centres = 5;
  auto capped = desk_map().query_box(desk_top);
  ASSERT_TRUE(capped.ok());
  EXPECT_EQ(capped->occupied_centres.size(), 5u);
  EXPECT_TRUE(capped->centres_truncated);
  EXPECT_EQ(capped->occupied, a->occupied);

  BoxQuery room;  // the whole room: pruned leaves count as all their voxels
  room.min = {-2.5, -2.0, 0.0};
  room.max = {2.5, 2.8, 2.6};
  auto r = desk_map().query_box(room);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->occupied + r->free + r->unknown, 100u * 96u * 52u);
  EXPECT_GT(r->free, 10 * r->occupied);
  EXPECT_GT(r->unknown, 0u);

  BoxQuery under;  // just under the desk top at its back: never seen
  under.min = {-0.3, 1.3, 0.5};
  under.max = {0.3, 1.4, 0.65};
  auto u = desk_map().query_box(under);
  ASSERT_TRUE(u.ok());
  EXPECT_EQ(u->occupied + u->free, 0u);
}

TEST(MapQueries, ElevationGridShowsTheDeskTopAndFlagsUnknownCells) {
  ElevationQuery q;
  q.min_xy = {-0.75, 0.75};
  q.max_xy = {-0.55, 0.9};
  q.cell_size_m = 0.05;
  q.z_min = 0.0;
  q.z_max = 1.2;
  auto grid = desk_map().elevation_grid(q);
  ASSERT_TRUE(grid.ok()) << grid.error();
  EXPECT_EQ(grid->cols, 4);
  EXPECT_EQ(grid->rows, 3);
  ASSERT_EQ(grid->cells.size(), 12u);
  // origin_xy is the centre of cell (0, 0).
  EXPECT_NEAR(grid->origin_xy.x(), -0.725, 1e-12);
  EXPECT_NEAR(grid->origin_xy.y(), 0.775, 1e-12);
  EXPECT_EQ(grid->resolution_m, 0.05);
  EXPECT_EQ(&grid->at(3, 2), &grid->cells[2 * 4 + 3]);
  for (const ElevationCell& c : grid->cells) {
    ASSERT_EQ(c.state, Occupancy::kOccupied);
    if (&c == &grid->at(0, 0)) continue;
    // The desk top is at 0.74 m: the top face of its voxel is 0.75.
    EXPECT_NEAR(c.top_z, 0.75, 1e-6);
  }
  // Cell (0, 0) is the column just inside the desk's left side panel (whose
  // inner face, at x = -0.75, lies on the column's edge): the rays grazing
  // the panel cleared the desk top's voxel there, and the panel's voxels
  // below are the column's highest. The desk top of the column beside it
  // only touches the cell's edge and does not count.
  EXPECT_NEAR(grid->at(0, 0).top_z, 0.5, 1e-6);

  // A strip from in front of the desk over it, past the back wall. The
  // cameras see the floor only under the desk (through its open front; the
  // desk top above it is in a box's shadow), and nothing behind the wall.
  q.min_xy = {-0.6, 0.3};
  q.max_xy = {-0.5, 3.3};
  q.cell_size_m = 0.1;
  q.z_min = -0.2;  // the floor's voxels may lie just below z = 0
  auto strip = desk_map().elevation_grid(q);
  ASSERT_TRUE(strip.ok());
  EXPECT_EQ(strip->cols, 1);
  EXPECT_EQ(strip->rows, 30);
  EXPECT_EQ(strip->cells.back().state, Occupancy::kUnknown);  // y 3.2-3.3, behind the wall
  const ElevationCell& floor = strip->cells[10];              // y 1.3-1.4, under the desk
  ASSERT_EQ(floor.state, Occupancy::kOccupied);
  EXPECT_NEAR(floor.top_z, 0.025, 0.025 + 1e-6);  // 0 or 0.05
  const ElevationCell& top = strip->cells[4];     // y 0.7-0.8, on the desk
  ASSERT_EQ(top.state, Occupancy::kOccupied);
  EXPECT_NEAR(top.top_z, 0.75, 1e-6);
}

// Exact columns on a hand-made map (test::FloorAndBox): cells of 2 x 2
// voxels, so cell (c, r) holds voxel columns i = 2c, 2c + 1 and j = 2r, 2r + 1.
TEST(MapQueries, ElevationColumnsCountTheirVoxelsAndTheTopLayer) {
  const auto map = test::floor_and_box_map();
  // The box's 2 x 2 x 2 blocks are single coarser leaves: the counts below
  // take in the voxels they stand for.
  int coarse_in_box = 0;
  map->read_tree([&](const octomap::OcTree& tree, const MapVersion&) {
    for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it)
      coarse_in_box += it.getDepth() < 16 && tree.isNodeOccupied(*it) && it.getZ() > 0.0;
  });
  EXPECT_EQ(coarse_in_box, 3);

  ElevationQuery q;
  q.min_xy = {0.0, 0.0};
  q.max_xy = {1.4, 1.0};
  q.cell_size_m = 0.1;
  q.z_min = -0.5;
  q.z_max = 1.0;
  auto grid = map->elevation_grid(q);
  ASSERT_TRUE(grid.ok()) << grid.error();
  ASSERT_EQ(grid->cols, 14);
  ASSERT_EQ(grid->rows, 10);
  const auto expect_cell = [&](int col, int row, float top, float bottom, uint32_t voxels,
                               uint32_t support, const char* what) {
    const ElevationCell& c = grid->at(col, row);
    ASSERT_EQ(c.state, Occupancy::kOccupied) << what;
    EXPECT_EQ(c.top_z, top) << what;
    EXPECT_EQ(c.bottom_z, bottom) << what;
    EXPECT_EQ(c.occupied_voxels, voxels) << what;
    EXPECT_EQ(c.top_support, support) << what;
  };
  // Floor: one layer, all four voxels carry a foot.
  expect_cell(1, 1, 0.05f, 0.0f, 4, 4, "floor");
  // On the box (three pruned leaves of 8 voxels): 2 x 2 columns of 6.
  expect_cell(5, 5, 0.30f, 0.0f, 24, 4, "box top");
  // The box's edge: 2 columns of the box (6 voxels each), 2 of floor; only
  // the box's two top voxels support, the lowest voxel is the floor's.
  expect_cell(4, 5, 0.30f, 0.0f, 14, 2, "box edge");
  // The box's corner: one box column and three floor voxels.
  expect_cell(4, 4, 0.30f, 0.0f, 9, 1, "box corner");
  // The post on the box's far corner: one column up to 0.50 beside three
  // floor voxels: a single supporting voxel.
  expect_cell(6, 6, 0.50f, 0.0f, 13, 1, "post");
  for (int row = 0; row < grid->rows; ++row) {
    for (const int col : {10, 11}) {
      EXPECT_EQ(grid->at(col, row).state, Occupancy::kFree) << col << ", " << row;
      EXPECT_EQ(grid->at(col, row).occupied_voxels, 0u);
    }
    for (const int col : {12, 13})
      EXPECT_EQ(grid->at(col, row).state, Occupancy::kUnknown) << col << ", " << row;
  }

  // The z range bounds every column: from 0.1 up the floor's column holds
  // only free voxels, the box's its upper four layers (half of its lowest
  // pruned leaf is outside); up to 0.2 the box's top is the range's top.
  q.z_min = 0.1;
  auto upper = map->elevation_grid(q);
  ASSERT_TRUE(upper.ok()) << upper.error();
  EXPECT_EQ(upper->at(1, 1).state, Occupancy::kFree);
  const ElevationCell& box_upper = upper->at(5, 5);
  ASSERT_EQ(box_upper.state, Occupancy::kOccupied);
  EXPECT_EQ(box_upper.top_z, 0.30f);
  EXPECT_EQ(box_upper.bottom_z, 0.10f);
  EXPECT_EQ(box_upper.occupied_voxels, 16u);
  EXPECT_EQ(box_upper.top_support, 4u);
  q.z_min = -0.5;
  q.z_max = 0.2;
  auto lower = map->elevation_grid(q);
  ASSERT_TRUE(lower.ok()) << lower.error();
  const ElevationCell& box_lower = lower->at(5, 5);
  ASSERT_EQ(box_lower.state, Occupancy::kOccupied);
  EXPECT_EQ(box_lower.top_z, 0.20f);
  EXPECT_EQ(box_lower.occupied_voxels, 16u);
  EXPECT_EQ(box_lower.top_support, 4u);

  // Cells of one voxel on the grid's voxel edges (0.05 / 0.05 and the like
  // round to either side): every voxel lands in its own cell only.
  q.min_xy = {0.4, 0.4};
  q.max_xy = {0.7, 0.7};
  q.cell_size_m = 0.05;
  q.z_max = 1.0;
  auto fine = map->elevation_grid(q);
  ASSERT_TRUE(fine.ok()) << fine.error();
  ASSERT_EQ(fine->cols, 6);
  uint64_t total = 0;
  for (const ElevationCell& c : fine->cells) {
    total += c.occupied_voxels;
    EXPECT_LE(c.top_support, 1u);
  }
  // 6 x 6 columns: 16 of the box (6 voxels), the post's 4 more, 20 of floor.
  EXPECT_EQ(total, 16u * 6u + 4u + 20u);
  EXPECT_EQ(fine->at(0, 0).top_z, 0.05f);  // voxel (8, 8): floor beside the box
  EXPECT_EQ(fine->at(1, 1).top_z, 0.30f);  // voxel (9, 9): the box
}

// A step's end: a cell's centre (to rounding: origin + col * cell) and its
// top_z exactly.
void expect_cell_top(const Eigen::Vector3d& p, double x, double y, float top) {
  EXPECT_NEAR(p.x(), x, 1e-12);
  EXPECT_NEAR(p.y(), y, 1e-12);
  EXPECT_EQ(p.z(), double{top});
}

// The largest step on the hand-made map is the post's (top 0.50) down to
// the floor (0.05) beside it; the box's edges (0.30 over 0.05) are lower.
TEST(MapQueries, StepHeightFindsTheLargestStepBetweenOccupiedNeighbours) {
  const auto map = test::floor_and_box_map();
  StepHeightQuery q;
  q.min_xy = {0.0, 0.0};
  q.max_xy = {1.4, 1.0};  // 14 x 10 cells: occupied x < 1, free to 1.2, then unknown
  q.cell_size_m = 0.1;
  q.z_min = -0.5;
  q.z_max = 1.0;
  auto a = map->step_height(q);
  ASSERT_TRUE(a.ok()) << a.error();
  EXPECT_EQ(a->frame_id, "map");
  EXPECT_EQ(a->resolution_m, 0.05);
  ASSERT_TRUE(a->found);
  // 10 x 10 occupied cells: 9 pairs along each row and each column.
  EXPECT_EQ(a->pairs_compared, 180u);
  EXPECT_EQ(a->step_m, double{0.50f} - double{0.05f});
  // The post's cell (6, 6) and its +x neighbour, the first of its two
  // floor neighbours in the grid's order.
  expect_cell_top(a->high, 0.65, 0.65, 0.50f);
  expect_cell_top(a->low, 0.75, 0.65, 0.05f);

  // Without the post's column (y up to 0.6): the box's edge over the floor;
  // the first such pair is below the box's corner, cell (4, 3) to (4, 4).
  q.max_xy = {1.4, 0.6};
  auto box = map->step_height(q);
  ASSERT_TRUE(box.ok()) << box.error();
  ASSERT_TRUE(box->found);
  EXPECT_EQ(box->step_m, double{0.30f} - double{0.05f});
  expect_cell_top(box->low, 0.45, 0.35, 0.05f);
  expect_cell_top(box->high, 0.45, 0.45, 0.30f);
  EXPECT_EQ(box->pairs_compared, 6u * 9u + 10u * 5u);

  // A column of floor cells beside free and unknown ones: only the floor's
  // own pairs are compared, and the floor is flat.
  q.min_xy = {0.9, 0.0};
  q.max_xy = {1.3, 1.0};
  auto edge = map->step_height(q);
  ASSERT_TRUE(edge.ok()) << edge.error();
  ASSERT_TRUE(edge->found);
  EXPECT_EQ(edge->pairs_compared, 9u);
  EXPECT_EQ(edge->step_m, 0.0);

  // Free and unknown cells only: nothing to compare, and the answer says so.
  q.min_xy = {1.0, 0.0};
  q.max_xy = {1.4, 1.0};
  auto none = map->step_height(q);
  ASSERT_TRUE(none.ok()) << none.error();
  EXPECT_FALSE(none->found);
  EXPECT_EQ(none->pairs_compared, 0u);
  EXPECT_EQ(none->step_m, 0.0);
}

TEST(MapQueries, StepHeightRefusesBadRegionsLikeTheElevationGrid) {
  const OccupancyMap& map = desk_map();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto expect_refused = [&](const StepHeightQuery& q, const std::string& reason) {
    auto a = map.step_height(q);
    ASSERT_FALSE(a.ok()) << reason;
    EXPECT_EQ(a.error().rfind("step-height query: ", 0), 0u) << a.error();
    EXPECT_NE(a.error().find(reason), std::string::npos) << a.error();
  };
  StepHeightQuery q;
  q.max_xy = {1, 1};
  q.min_xy = {nan, 0};
  expect_refused(q, "region not finite");
  q.min_xy = {0, 0};
  q.z_max = std::numeric_limits<double>::infinity();
  expect_refused(q, "region not finite");
  q.z_max = 3.0;
  q.max_xy = {0, 1};
  expect_refused(q, "max must exceed min");
  q.max_xy = {1, 1};
  q.z_max = q.z_min;
  expect_refused(q, "max must exceed min");
  q.z_max = 3.0;
  for (const double cell : {0.0, -0.1, nan}) {
    q.cell_size_m = cell;
    expect_refused(q, "cell_size_m must be finite and > 0");
  }
  q.cell_size_m = 1e-5;
  expect_refused(q, "more than the limit of 1000000");
  q.cell_size_m = 0.1;
  q.max_xy = {1000, 1};
  expect_refused(q, "an edge exceeds the limit of 50 m");
  q.min_xy = {4e9, 0};
  q.max_xy = {4e9 + 1, 1};
  expect_refused(q, "the region leaves the map's extent");
}

TEST(MapQueries, WholeMapBytesAreOctoMapFiles) {
  auto bt = desk_map().map_bytes(MapFormat::kBinary);
  auto ot = desk_map().map_bytes(MapFormat::kFull);
  ASSERT_TRUE(bt.ok() && ot.ok());
  EXPECT_EQ(bt->version.map_version, 4u);
  const std::string header(bt->bytes.begin(), bt->bytes.begin() + 25);
  EXPECT_EQ(header, "# Octomap OcTree binary f");
  EXPECT_LT(bt->bytes.size(), ot->bytes.size());
}

// Every answer names the configured world frame, an empty map's too.
TEST(MapQueries, EveryAnswerNamesTheConfiguredFrame) {
  EXPECT_EQ(desk_map().summary()->frame_id, "map");  // the default
  MapConfig config = test_config();
  config.frame_id = "world_gravity";
  const OccupancyMap map(config);
  PointsQuery points;
  points.points = {{0, 0, 0}};
  RayQuery ray;
  BoxQuery box;
  box.max = {1, 1, 1};
  ElevationQuery grid;
  grid.max_xy = {1, 1};
  auto p = map.query_points(points);
  auto r = map.cast_ray(ray);
  auto b = map.query_box(box);
  auto g = map.elevation_grid(grid);
  auto m = map.map_bytes(MapFormat::kBinary);
  auto s = map.summary();
  ASSERT_TRUE(p.ok() && r.ok() && b.ok() && g.ok() && m.ok() && s.ok());
  for (const std::string* frame :
       {&p->frame_id, &r->frame_id, &b->frame_id, &g->frame_id, &m->frame_id, &s->frame_id})
    EXPECT_EQ(*frame, "world_gravity");
}

TEST(MapQueries, BadRequestsGetAReasonNeverACrash) {
  const OccupancyMap& map = desk_map();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const auto expect_error = [](const auto& result, const char* what) {
    ASSERT_FALSE(result.ok()) << what;
    EXPECT_FALSE(result.error().empty()) << what;
  };

  PointsQuery points;
  expect_error(map.query_points(points), "no points");
  points.points = {{0, 0, 0}, {nan, 0, 0}};
  expect_error(map.query_points(points), "NaN point");
  points.points = {{0, inf, 0}};
  expect_error(map.query_points(points), "inf point");
  points.points.assign(map.config().limits.max_points + 1, Eigen::Vector3d::Zero());
  expect_error(map.query_points(points), "too many points");

  RayQuery ray;
  ray.direction = Eigen::Vector3d::Zero();
  expect_error(map.cast_ray(ray), "zero direction");
  ray.direction = {1, 0, 0};
  ray.origin = {nan, 0, 0};
  expect_error(map.cast_ray(ray), "NaN origin");
  ray.origin = {0, 0, 1};
  ray.max_range_m = nan;
  expect_error(map.cast_ray(ray), "NaN range");
  ray.max_range_m = inf;
  expect_error(map.cast_ray(ray), "infinite range");
  ray.max_range_m = map.config().limits.max_ray_range_m * 2;
  expect_error(map.cast_ray(ray), "range over the limit");
  ray.max_range_m = 5.0;
  ray.origin = {1637.0, 0, 0};
  expect_error(map.cast_ray(ray), "ray leaving the extent");

  BoxQuery box;
  box.min = {1, 1, 1};
  box.max = {0, 2, 2};
  expect_error(map.query_box(box), "inverted box");
  box.max = {1, 2, 2};
  expect_error(map.query_box(box), "flat box");
  box.max = {2, 2, nan};
  expect_error(map.query_box(box), "NaN box");
  box.min = {-100, -100, -100};
  box.max = {100, 100, 100};
  expect_error(map.query_box(box), "huge box");
  box.min = {1630, 0, 0};
  box.max = {1640, 1, 1};
  expect_error(map.query_box(box), "box outside the extent");
  box.min = {0, 0, 0};
  box.max = {1, 1, 1};
  box.max_centres = map.config().limits.max_box_centres + 1;
  expect_error(map.query_box(box), "centre cap over the limit");

  ElevationQuery grid;
  grid.min_xy = {0, 0};
  grid.max_xy = {1, 1};
  grid.cell_size_m = 0.0;
  expect_error(map.elevation_grid(grid), "zero cell");
  grid.cell_size_m = -0.1;
  expect_error(map.elevation_grid(grid), "negative cell");
  grid.cell_size_m = nan;
  expect_error(map.elevation_grid(grid), "NaN cell");
  grid.cell_size_m = 1e-5;
  expect_error(map.elevation_grid(grid), "too many cells");
  grid.cell_size_m = 0.1;
  grid.max_xy = {-1, 1};
  expect_error(map.elevation_grid(grid), "inverted grid");
  grid.max_xy = {1, 1};
  grid.z_max = grid.z_min;
  expect_error(map.elevation_grid(grid), "empty z range");
  grid.z_max = 3.0;
  grid.max_xy = {1000, 1};
  expect_error(map.elevation_grid(grid), "huge grid");

  // The map still answers.
  points.points = {{0, 0.5, 1.0}};
  EXPECT_TRUE(map.query_points(points).ok());
}

// Found by fuzz_map_request: a point, ray or box far outside the map's
// extent reached OctoMap's unchecked float-to-int conversion (undefined
// behaviour; UBSan aborted). Now such points are unknown and such rays and
// boxes are refused as leaving the extent.
TEST(MapQueries, FarAwayCoordinatesAreOutsideTheExtent) {
  const OccupancyMap& map = desk_map();
  PointsQuery points;
  points.points = {{-2.3384e49, 0, 0}, {0, 1.0737e8, 0}, {0, 0, -3e9}, {0, 0.5, 1.0}};
  auto answer = map.query_points(points);
  ASSERT_TRUE(answer.ok()) << answer.error();
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(answer->points[i].state, Occupancy::kUnknown) << i;

  RayQuery ray;
  ray.origin = {1e12, 0, 0};
  EXPECT_FALSE(map.cast_ray(ray).ok());
  BoxQuery box;
  box.min = {1e10, 0, 0};
  box.max = {1e10 + 1, 1, 1};
  EXPECT_FALSE(map.query_box(box).ok());
  ElevationQuery grid;
  grid.min_xy = {4e9, 0};
  grid.max_xy = {4e9 + 1, 1};
  EXPECT_FALSE(map.elevation_grid(grid).ok());
}

// Found by fuzz_map_request: with a cell size near the smallest double,
// the cell index of a voxel edge just outside the grid overflowed the
// conversion to int (undefined behaviour), and a region thinner than
// 1e-9 cells counted 0 rows, so 0 x any number of columns passed the cell
// limit. Both are answered or refused now, never undefined.
TEST(MapQueries, TinyCellsNeitherOverflowNorSlipPastTheLimit) {
  const OccupancyMap& map = desk_map();
  ElevationQuery grid;
  grid.min_xy = {0.0, 8.0868664911295234e-320};
  grid.max_xy = {1.0426638518486962e-309, 1.0426638518486962e-309};
  grid.z_min = 8.1046528543798083e-320;
  grid.z_max = 3.473282711486731e-310;
  grid.cell_size_m = 3.4783755005502744e-310;
  auto tiny = map.elevation_grid(grid);
  ASSERT_TRUE(tiny.ok()) << tiny.error();
  EXPECT_EQ(static_cast<size_t>(tiny->cols) * tiny->rows, tiny->cells.size());

  grid.min_xy = {-25.0, 0.0};
  grid.max_xy = {25.0, 1e-25};
  grid.z_min = -1.0;
  grid.z_max = 3.0;
  grid.cell_size_m = 1e-15;  // 5e16 columns, "0" rows
  auto thin = map.elevation_grid(grid);
  ASSERT_FALSE(thin.ok());
  EXPECT_NE(thin.error().find("more than the limit"), std::string::npos) << thin.error();
}

}  // namespace
}  // namespace rgbd::map

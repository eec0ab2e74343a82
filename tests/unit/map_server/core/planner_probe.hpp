#pragma once

// A small "planner" written against MapQuery& only (common/map_query.hpp),
// for the tests that run it on an in-process map and on the map server and
// expect the very same plan.

#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/map_query.hpp"

namespace rgbd::test {

// --- "planner" code: knows MapQuery only ------------------------------------

// Where a foot may go along a strip: the elevation grid's occupied cells
// whose centre is confirmed occupied just below the top, and whose
// neighbourhood box has no more than a few occupied voxels above the top.
struct Foothold {
  int col = 0;
  int row = 0;
  float top_z = 0.0f;
  Occupancy below = Occupancy::kUnknown;
  uint64_t clutter = 0;
};

struct Plan {
  MapVersion version;
  std::vector<Foothold> footholds;
  int unknown_cells = 0;
  int free_cells = 0;
  // A look straight down from above each foothold: where it lands.
  std::vector<double> drop_m;
  std::vector<RayOutcome> drop_outcome;
  std::string error;
};

inline Plan plan_footholds(const MapQuery& map, const ElevationQuery& region) {
  Plan plan;
  auto grid = map.elevation_grid(region);
  if (!grid) {
    plan.error = grid.error();
    return plan;
  }
  plan.version = grid->version;
  PointsQuery below;
  for (int row = 0; row < grid->rows; ++row) {
    for (int col = 0; col < grid->cols; ++col) {
      const ElevationCell& cell = grid->at(col, row);
      if (cell.state == Occupancy::kUnknown) ++plan.unknown_cells;
      if (cell.state == Occupancy::kFree) ++plan.free_cells;
      if (cell.state != Occupancy::kOccupied) continue;
      Foothold f;
      f.col = col;
      f.row = row;
      f.top_z = cell.top_z;
      plan.footholds.push_back(f);
      const Eigen::Vector2d centre =
          grid->origin_xy + grid->cell_size_m * Eigen::Vector2d(col, row);
      below.points.emplace_back(centre.x(), centre.y(), cell.top_z - 0.5 * grid->resolution_m);
    }
  }
  if (below.points.empty()) return plan;
  auto occupancy = map.query_points(below);
  if (!occupancy) {
    plan.error = occupancy.error();
    return plan;
  }
  for (size_t i = 0; i < plan.footholds.size(); ++i) {
    Foothold& f = plan.footholds[i];
    f.below = occupancy->points[i].state;
    BoxQuery around;
    around.min = {below.points[i].x() - 0.1, below.points[i].y() - 0.1, f.top_z + 0.01};
    around.max = {below.points[i].x() + 0.1, below.points[i].y() + 0.1, f.top_z + 0.3};
    auto box = map.query_box(around);
    if (!box) {
      plan.error = box.error();
      return plan;
    }
    f.clutter = box->occupied;
    RayQuery down;
    down.origin = {below.points[i].x(), below.points[i].y(), region.z_max + 0.3};
    down.direction = {0, 0, -1};
    down.max_range_m = 0.0;  // the map's limit
    down.ignore_unknown = true;
    auto ray = map.cast_ray(down);
    if (!ray) {
      plan.error = ray.error();
      return plan;
    }
    plan.drop_m.push_back(ray->distance_m);
    plan.drop_outcome.push_back(ray->outcome);
  }
  return plan;
}

// Every field of two plans is equal (exactly: the wire carries the doubles
// and floats bit for bit).
inline void expect_same_plan(const Plan& a, const Plan& b) {
  ASSERT_TRUE(a.error.empty()) << a.error;
  ASSERT_TRUE(b.error.empty()) << b.error;
  EXPECT_EQ(a.version.map_version, b.version.map_version);
  EXPECT_EQ(a.version.graph_version, b.version.graph_version);
  EXPECT_EQ(a.unknown_cells, b.unknown_cells);
  EXPECT_EQ(a.free_cells, b.free_cells);
  ASSERT_EQ(a.footholds.size(), b.footholds.size());
  for (size_t i = 0; i < a.footholds.size(); ++i) {
    EXPECT_EQ(a.footholds[i].col, b.footholds[i].col) << i;
    EXPECT_EQ(a.footholds[i].row, b.footholds[i].row) << i;
    EXPECT_EQ(a.footholds[i].top_z, b.footholds[i].top_z) << i;
    EXPECT_EQ(a.footholds[i].below, b.footholds[i].below) << i;
    EXPECT_EQ(a.footholds[i].clutter, b.footholds[i].clutter) << i;
  }
  EXPECT_EQ(a.drop_m, b.drop_m);
  EXPECT_EQ(a.drop_outcome, b.drop_outcome);
}

}  // namespace rgbd::test

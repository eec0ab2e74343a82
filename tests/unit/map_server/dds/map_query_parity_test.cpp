// One planner, two maps: code written against MapQuery& gets the very same
// answers from the in-process OccupancyMap and from a PlannerClient talking
// to a real MapNode (DDS request/reply on a private domain, one-host
// profile) that serves that same map in this process. Errors too: the
// client's refusal carries the core's reason.

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "clients/planner/planner_client.hpp"
#include "common/map_query.hpp"
#include "map_server/dds/map_node.hpp"
#include "tests/unit/map_server/core/map_test_scene.hpp"
#include "tests/unit/map_server/core/planner_probe.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

// --- the two maps -----------------------------------------------------------

uint32_t private_domain() {
  return static_cast<uint32_t>((static_cast<size_t>(::getpid()) * 2654435761u + 17) % 200) + 1;
}

class MapQueryParity : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    map_ = map::test::map_with(2, map::test::test_config()).release();
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("map_query_parity_" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    map::MapNodeOptions options;
    options.dds_xml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
    options.domain = private_domain();
    options.map_dir = dir_->string();
    auto node = map::MapNode::create(options, *map_);
    ASSERT_TRUE(node.ok()) << node.error();
    node_ = node.value().release();
    stop_ = new std::atomic<bool>(false);
    server_ = new std::thread([] { node_->run(*stop_); });
    planner::ClientOptions client_options;
    client_options.dds_xml = options.dds_xml;
    client_options.domain = options.domain;
    client_options.client_id = "parity-test";
    client_options.timeout = 5s;
    auto client = planner::PlannerClient::connect(client_options);
    ASSERT_TRUE(client.ok()) << client.error();
    client_ = client.value().release();
    ASSERT_TRUE(client_->wait_for_server(30s));
  }
  static void TearDownTestSuite() {
    delete client_;
    if (stop_) *stop_ = true;
    if (server_) server_->join();
    delete server_;
    delete node_;
    delete stop_;
    delete map_;
    if (dir_) fs::remove_all(*dir_);
    delete dir_;
  }

  static map::OccupancyMap* map_;
  static map::MapNode* node_;
  static planner::PlannerClient* client_;
  static std::atomic<bool>* stop_;
  static std::thread* server_;
  static fs::path* dir_;
};

map::OccupancyMap* MapQueryParity::map_ = nullptr;
map::MapNode* MapQueryParity::node_ = nullptr;
planner::PlannerClient* MapQueryParity::client_ = nullptr;
std::atomic<bool>* MapQueryParity::stop_ = nullptr;
std::thread* MapQueryParity::server_ = nullptr;
fs::path* MapQueryParity::dir_ = nullptr;

void expect_same_version(const MapVersion& a, const MapVersion& b) {
  EXPECT_EQ(a.map_version, b.map_version);
  EXPECT_EQ(a.graph_version, b.graph_version);
}

// The frame both name: the map's configured one, the same over the wire.
template <typename Answer>
void expect_same_frame(const Answer& remote, const Answer& core) {
  EXPECT_EQ(core.frame_id, "map");
  EXPECT_EQ(remote.frame_id, core.frame_id);
}

// A refusal over the wire is the core's reason behind the client's prefix.
template <typename A, typename B>
void expect_same_refusal(const Result<A>& core, const Result<B>& remote, const char* what) {
  ASSERT_FALSE(core.ok()) << what;
  ASSERT_FALSE(remote.ok()) << what;
  EXPECT_EQ(remote.error(), "map server refused the request: " + core.error()) << what;
}

TEST_F(MapQueryParity, APlannerGetsTheSameAnswersInProcessAndOverDds) {
  const MapQuery& core = *map_;
  const MapQuery& remote = *client_;
  // A strip in front of the desk, over it and past the back wall.
  ElevationQuery strip;
  strip.min_xy = {-0.9, 0.3};
  strip.max_xy = {-0.3, 3.3};
  strip.cell_size_m = 0.1;
  strip.z_min = -0.2;
  strip.z_max = 1.2;
  const test::Plan a = test::plan_footholds(core, strip);
  const test::Plan b = test::plan_footholds(remote, strip);
  test::expect_same_plan(a, b);
  // The plan is not trivial: the desk top and the floor, unknown space
  // behind the wall.
  EXPECT_GT(a.footholds.size(), 20u);
  EXPECT_GT(a.unknown_cells, 0);
  EXPECT_GT(a.version.map_version, 0u);
  int hits = 0;
  for (RayOutcome o : a.drop_outcome) hits += o == RayOutcome::kHit;
  EXPECT_GT(hits, 0);
}

TEST_F(MapQueryParity, EveryAnswerIsIdenticalFieldByField) {
  const MapQuery& core = *map_;
  const MapQuery& remote = *client_;

  // Straight up from the first camera: unknown space, unless ignored.
  RayQuery up;
  up.origin = map::test::desk_scene().keyframes[0].T_world_cam.translation();
  up.direction = {0, 0, 1};
  up.max_range_m = 1.0;
  for (const bool ignore : {false, true}) {
    up.ignore_unknown = ignore;
    auto c = core.cast_ray(up);
    auto r = remote.cast_ray(up);
    ASSERT_TRUE(c.ok() && r.ok()) << c.error() << r.error();
    EXPECT_EQ(c->outcome, ignore ? RayOutcome::kNoHit : RayOutcome::kUnknown);
    EXPECT_EQ(r->outcome, c->outcome);
    EXPECT_EQ(r->end, c->end);
    EXPECT_EQ(r->distance_m, c->distance_m);
    EXPECT_EQ(r->resolution_m, c->resolution_m);
    expect_same_version(r->version, c->version);
    expect_same_frame(*r, *c);
  }

  BoxQuery room;
  room.min = {-2.5, -2.0, 0.0};
  room.max = {2.5, 2.8, 2.6};
  room.want_occupied_centres = true;
  room.max_centres = 500;
  auto cb = core.query_box(room);
  auto rb = remote.query_box(room);
  ASSERT_TRUE(cb.ok() && rb.ok());
  EXPECT_EQ(rb->occupied, cb->occupied);
  EXPECT_EQ(rb->free, cb->free);
  EXPECT_EQ(rb->unknown, cb->unknown);
  EXPECT_EQ(rb->occupied_centres, cb->occupied_centres);
  EXPECT_TRUE(cb->centres_truncated);
  EXPECT_EQ(rb->centres_truncated, cb->centres_truncated);
  EXPECT_EQ(rb->resolution_m, 0.05);
  expect_same_frame(*rb, *cb);

  PointsQuery points;
  for (const Eigen::Vector3d& c : cb->occupied_centres) points.points.push_back(c);
  points.points.push_back(up.origin);
  points.points.emplace_back(100.0, 100.0, 100.0);
  auto cp = core.query_points(points);
  auto rp = remote.query_points(points);
  ASSERT_TRUE(cp.ok() && rp.ok());
  ASSERT_EQ(rp->points.size(), cp->points.size());
  for (size_t i = 0; i < cp->points.size(); ++i) {
    EXPECT_EQ(rp->points[i].state, cp->points[i].state) << i;
    EXPECT_EQ(rp->points[i].probability, cp->points[i].probability) << i;
  }
  EXPECT_EQ(cp->points.front().state, Occupancy::kOccupied);
  EXPECT_EQ(cp->points.back().state, Occupancy::kUnknown);
  expect_same_frame(*rp, *cp);

  ElevationQuery grid;
  grid.min_xy = {-1.0, -1.0};
  grid.max_xy = {1.0, 3.0};
  grid.cell_size_m = 0.1;
  auto cg = core.elevation_grid(grid);
  auto rg = remote.elevation_grid(grid);
  ASSERT_TRUE(cg.ok() && rg.ok());
  EXPECT_EQ(rg->cols, cg->cols);
  EXPECT_EQ(rg->rows, cg->rows);
  EXPECT_EQ(rg->origin_xy, cg->origin_xy);
  EXPECT_EQ(cg->origin_xy, Eigen::Vector2d(-0.95, -0.95));  // the centre of cell (0, 0)
  EXPECT_EQ(rg->cell_size_m, cg->cell_size_m);
  expect_same_frame(*rg, *cg);
  ASSERT_EQ(rg->cells.size(), cg->cells.size());
  for (size_t i = 0; i < cg->cells.size(); ++i) {
    EXPECT_EQ(rg->cells[i].state, cg->cells[i].state) << i;
    EXPECT_EQ(rg->cells[i].top_z, cg->cells[i].top_z) << i;
    EXPECT_EQ(rg->cells[i].bottom_z, cg->cells[i].bottom_z) << i;
    EXPECT_EQ(rg->cells[i].occupied_voxels, cg->cells[i].occupied_voxels) << i;
    EXPECT_EQ(rg->cells[i].top_support, cg->cells[i].top_support) << i;
  }
  // Not a grid of empty columns: both sides have counts to compare.
  uint64_t voxels = 0;
  for (const ElevationCell& c : cg->cells) voxels += c.occupied_voxels;
  EXPECT_GT(voxels, 100u);

  StepHeightQuery step;
  step.min_xy = grid.min_xy;
  step.max_xy = grid.max_xy;
  step.cell_size_m = grid.cell_size_m;
  auto cst = core.step_height(step);
  auto rst = remote.step_height(step);
  ASSERT_TRUE(cst.ok() && rst.ok()) << rst.error();
  EXPECT_TRUE(cst->found);
  EXPECT_GT(cst->pairs_compared, 100u);
  EXPECT_EQ(rst->found, cst->found);
  EXPECT_EQ(rst->step_m, cst->step_m);
  EXPECT_EQ(rst->low, cst->low);
  EXPECT_EQ(rst->high, cst->high);
  EXPECT_EQ(rst->pairs_compared, cst->pairs_compared);
  EXPECT_EQ(rst->resolution_m, cst->resolution_m);
  expect_same_version(rst->version, cst->version);
  expect_same_frame(*rst, *cst);
  // Nothing to compare in unknown space, on both sides alike.
  step.min_xy = {10.0, 10.0};
  step.max_xy = {11.0, 11.0};
  auto cnone = core.step_height(step);
  auto rnone = remote.step_height(step);
  ASSERT_TRUE(cnone.ok() && rnone.ok()) << rnone.error();
  EXPECT_FALSE(cnone->found);
  EXPECT_FALSE(rnone->found);
  EXPECT_EQ(rnone->pairs_compared, 0u);

  for (const MapFormat f : {MapFormat::kBinary, MapFormat::kFull}) {
    auto cm = core.map_bytes(f);
    auto rm = remote.map_bytes(f);
    ASSERT_TRUE(cm.ok() && rm.ok()) << rm.error();
    EXPECT_EQ(rm->format, f);
    EXPECT_EQ(rm->bytes, cm->bytes) << to_string(f);
    expect_same_version(rm->version, cm->version);
    expect_same_frame(*rm, *cm);
  }

  auto cs = core.summary();
  auto rs = remote.summary();
  ASSERT_TRUE(cs.ok() && rs.ok());
  expect_same_version(rs->version, cs->version);
  EXPECT_EQ(rs->resolution_m, cs->resolution_m);
  expect_same_frame(*rs, *cs);
  EXPECT_EQ(rs->keyframes, 2u);
  EXPECT_EQ(rs->keyframes, cs->keyframes);
  EXPECT_EQ(rs->tree_nodes, cs->tree_nodes);
  EXPECT_EQ(rs->memory_bytes, cs->memory_bytes);
  EXPECT_EQ(rs->reintegrations, cs->reintegrations);
}

TEST_F(MapQueryParity, RefusalsCarryTheCoresReason) {
  const MapQuery& core = *map_;
  const MapQuery& remote = *client_;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  PointsQuery points;
  points.points = {{nan, 0, 0}};
  expect_same_refusal(core.query_points(points), remote.query_points(points), "NaN point");
  RayQuery ray;
  ray.max_range_m = 1e6;
  expect_same_refusal(core.cast_ray(ray), remote.cast_ray(ray), "range over the limit");
  BoxQuery box;
  box.min = {1, 1, 1};
  expect_same_refusal(core.query_box(box), remote.query_box(box), "inverted box");
  ElevationQuery grid;
  grid.min_xy = {-1e4, -1e4};
  grid.max_xy = {1e4, 1e4};
  grid.cell_size_m = 0.01;
  expect_same_refusal(core.elevation_grid(grid), remote.elevation_grid(grid), "huge grid");
  StepHeightQuery step;
  step.min_xy = grid.min_xy;
  step.max_xy = grid.max_xy;
  step.cell_size_m = grid.cell_size_m;
  expect_same_refusal(core.step_height(step), remote.step_height(step), "huge step region");
  step.max_xy = {1.0, 1.0};
  step.min_xy = {0.0, nan};
  expect_same_refusal(core.step_height(step), remote.step_height(step), "NaN step region");
  // The server goes on answering.
  EXPECT_TRUE(remote.summary().ok());
}

}  // namespace
}  // namespace rgbd

// map/request and map/reply on the wire: every query and every answer of
// common/map_query.hpp survives the one conversion and the CDR bytes
// exactly, and replies no map server sends are refused.

#include "common/dds/map_query_messages.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "rgbd_msg/rgbd_mapPubSubTypes.h"

namespace rgbd::dds {
namespace {

// Through the bytes a DataWriter sends and a DataReader reads.
template <typename PubSubType, typename Message>
Message through_cdr(const Message& in) {
  PubSubType type;
  Message copy = in;
  const uint32_t size = type.getSerializedSizeProvider(&copy)();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(size);
  EXPECT_TRUE(type.serialize(&copy, &payload));
  Message out;
  EXPECT_TRUE(type.deserialize(&payload, &out));
  return out;
}

rgbd_msg::MapRequest wire(const rgbd_msg::MapRequest& m) {
  return through_cdr<rgbd_msg::MapRequestPubSubType>(m);
}
rgbd_msg::MapReply wire(const rgbd_msg::MapReply& m) {
  return through_cdr<rgbd_msg::MapReplyPubSubType>(m);
}

template <typename Query>
Query request_round_trip(const Query& in, rgbd_msg::MapQueryType expected_type) {
  const rgbd_msg::MapRequest m = wire(to_msg(in));
  EXPECT_EQ(m.type(), expected_type);
  Query out;
  from_msg(m, &out);
  return out;
}

template <typename Answer>
Answer reply_round_trip(const Answer& in) {
  rgbd_msg::MapReply m;
  to_msg(in, &m);
  Answer out;
  const Status s = from_msg(wire(m), &out);
  EXPECT_TRUE(s.ok()) << s.error();
  return out;
}

const MapVersion kVersion{12345678901234ull, 77};
const char* const kFrame = "world_gravity";

TEST(WireMapQueries, RequestsRoundTripExactly) {
  PointsQuery points;
  points.points = {{0.1, -2.5, 3e-7}, {1e9, -0.0, 42.0}};
  EXPECT_EQ(request_round_trip(points, rgbd_msg::MAP_QUERY_POINTS).points, points.points);

  RayQuery ray;
  ray.origin = {0.5, 0.25, -1.0};
  ray.direction = {0.0, 0.6, 0.8};
  ray.max_range_m = 3.75;
  for (const bool ignore : {false, true}) {
    ray.ignore_unknown = ignore;
    const RayQuery out = request_round_trip(ray, rgbd_msg::MAP_QUERY_RAY);
    EXPECT_EQ(out.origin, ray.origin);
    EXPECT_EQ(out.direction, ray.direction);
    EXPECT_EQ(out.max_range_m, ray.max_range_m);
    EXPECT_EQ(out.ignore_unknown, ignore);
  }

  BoxQuery box;
  box.min = {-1.0, -2.0, 0.0};
  box.max = {1.5, 2.5, 3.0};
  box.want_occupied_centres = true;
  box.max_centres = 321;
  const BoxQuery box_out = request_round_trip(box, rgbd_msg::MAP_QUERY_BOX);
  EXPECT_EQ(box_out.min, box.min);
  EXPECT_EQ(box_out.max, box.max);
  EXPECT_TRUE(box_out.want_occupied_centres);
  EXPECT_EQ(box_out.max_centres, 321u);
  // A cap beyond 32 bits stays beyond any server's cap.
  box.max_centres = size_t{1} << 40;
  EXPECT_EQ(request_round_trip(box, rgbd_msg::MAP_QUERY_BOX).max_centres,
            std::numeric_limits<uint32_t>::max());

  ElevationQuery grid;
  grid.min_xy = {-1.25, 0.5};
  grid.max_xy = {2.0, 3.5};
  grid.cell_size_m = 0.1;
  grid.z_min = -0.2;
  grid.z_max = 1.8;
  const ElevationQuery grid_out = request_round_trip(grid, rgbd_msg::MAP_QUERY_ELEVATION);
  EXPECT_EQ(grid_out.min_xy, grid.min_xy);
  EXPECT_EQ(grid_out.max_xy, grid.max_xy);
  EXPECT_EQ(grid_out.cell_size_m, grid.cell_size_m);
  EXPECT_EQ(grid_out.z_min, grid.z_min);
  EXPECT_EQ(grid_out.z_max, grid.z_max);

  StepHeightQuery step;
  step.min_xy = {-0.75, 0.25};
  step.max_xy = {1.5, 2.5};
  step.cell_size_m = 0.04;
  step.z_min = -0.3;
  step.z_max = 2.2;
  const StepHeightQuery step_out = request_round_trip(step, rgbd_msg::MAP_QUERY_STEP_HEIGHT);
  EXPECT_EQ(step_out.min_xy, step.min_xy);
  EXPECT_EQ(step_out.max_xy, step.max_xy);
  EXPECT_EQ(step_out.cell_size_m, step.cell_size_m);
  EXPECT_EQ(step_out.z_min, step.z_min);
  EXPECT_EQ(step_out.z_max, step.z_max);

  for (const MapFormat f : {MapFormat::kBinary, MapFormat::kFull}) {
    const rgbd_msg::MapRequest m = wire(map_bytes_request(f));
    EXPECT_EQ(m.type(), rgbd_msg::MAP_QUERY_FULL_MAP);
    auto format = map_format_from_msg(m.format());
    ASSERT_TRUE(format.ok()) << format.error();
    EXPECT_EQ(*format, f);
  }
  // A default request asks for the .bt, as before the format field.
  auto default_format = map_format_from_msg(rgbd_msg::MapRequest().format());
  ASSERT_TRUE(default_format.ok());
  EXPECT_EQ(*default_format, MapFormat::kBinary);
  EXPECT_EQ(wire(summary_request()).type(), rgbd_msg::MAP_QUERY_STATS);
  const rgbd_msg::MapRequest save = wire(save_request("map.ot"));
  EXPECT_EQ(save.type(), rgbd_msg::MAP_QUERY_SAVE);
  EXPECT_EQ(save.path(), "map.ot");
}

TEST(WireMapQueries, AnswersRoundTripExactly) {
  PointsAnswer points;
  points.version = kVersion;
  points.frame_id = kFrame;
  points.resolution_m = 0.05;
  points.points = {{Occupancy::kOccupied, 0.97f}, {Occupancy::kFree, 0.12f}, {}};
  const PointsAnswer p = reply_round_trip(points);
  EXPECT_EQ(p.version.map_version, kVersion.map_version);
  EXPECT_EQ(p.version.graph_version, kVersion.graph_version);
  EXPECT_EQ(p.resolution_m, 0.05);
  EXPECT_EQ(p.frame_id, kFrame);
  ASSERT_EQ(p.points.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(p.points[i].state, points.points[i].state);
    EXPECT_EQ(p.points[i].probability, points.points[i].probability);
  }

  for (const RayOutcome outcome : {RayOutcome::kHit, RayOutcome::kNoHit, RayOutcome::kUnknown}) {
    RayAnswer ray;
    ray.version = kVersion;
    ray.frame_id = kFrame;
    ray.resolution_m = 0.02;
    ray.outcome = outcome;
    ray.end = {1.0, 2.0, 3.125};
    ray.distance_m = 3.5;
    const RayAnswer r = reply_round_trip(ray);
    EXPECT_EQ(r.outcome, outcome) << to_string(outcome);
    EXPECT_EQ(r.end, ray.end);
    EXPECT_EQ(r.distance_m, ray.distance_m);
    EXPECT_EQ(r.version.map_version, kVersion.map_version);
    EXPECT_EQ(r.resolution_m, 0.02);
    EXPECT_EQ(r.frame_id, kFrame);
  }

  BoxAnswer box;
  box.version = kVersion;
  box.frame_id = kFrame;
  box.resolution_m = 0.05;
  box.occupied = 7;
  box.free = 1ull << 40;
  box.unknown = 3;
  box.occupied_centres = {{0.025, 0.075, -0.025}, {1.025, 2.025, 3.025}};
  box.centres_truncated = true;
  const BoxAnswer b = reply_round_trip(box);
  EXPECT_EQ(b.occupied, box.occupied);
  EXPECT_EQ(b.free, box.free);
  EXPECT_EQ(b.unknown, box.unknown);
  EXPECT_EQ(b.occupied_centres, box.occupied_centres);
  EXPECT_TRUE(b.centres_truncated);
  EXPECT_EQ(b.resolution_m, 0.05);
  EXPECT_EQ(b.frame_id, kFrame);

  ElevationAnswer grid;
  grid.version = kVersion;
  grid.frame_id = kFrame;
  grid.resolution_m = 0.05;
  grid.cols = 3;
  grid.rows = 2;
  grid.cell_size_m = 0.1;
  grid.origin_xy = {-0.95, 0.05};  // a cell centre
  grid.cells = {{Occupancy::kOccupied, 0.75f, 0.0f, 16, 4},
                {Occupancy::kFree, 0.0f},
                {Occupancy::kUnknown, 0.0f},
                {Occupancy::kOccupied, -0.05f, -0.35f, 4000000000u, 3},
                {Occupancy::kOccupied, 0.0f, -0.05f, 1, 1},
                {Occupancy::kFree, 0.0f}};
  rgbd_msg::MapReply grid_msg;
  to_msg(grid, &grid_msg);
  EXPECT_EQ(grid_msg.grid_origin_x(), -0.95);  // the centre, not the corner
  // Columns without an occupied voxel carry no bottom and no counts.
  EXPECT_TRUE(std::isnan(grid_msg.elevation_bottom()[1]));
  EXPECT_TRUE(std::isnan(grid_msg.elevation_bottom()[2]));
  EXPECT_EQ(grid_msg.occupied_voxels()[2], 0u);
  const ElevationAnswer g = reply_round_trip(grid);
  EXPECT_EQ(g.cols, 3);
  EXPECT_EQ(g.rows, 2);
  EXPECT_EQ(g.cell_size_m, 0.1);
  EXPECT_EQ(g.origin_xy, grid.origin_xy);
  EXPECT_EQ(g.frame_id, kFrame);
  ASSERT_EQ(g.cells.size(), 6u);
  for (size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(g.cells[i].state, grid.cells[i].state) << i;
    EXPECT_EQ(g.cells[i].top_z, grid.cells[i].top_z) << i;
    EXPECT_EQ(g.cells[i].bottom_z, grid.cells[i].bottom_z) << i;
    EXPECT_EQ(g.cells[i].occupied_voxels, grid.cells[i].occupied_voxels) << i;
    EXPECT_EQ(g.cells[i].top_support, grid.cells[i].top_support) << i;
  }

  for (const MapFormat f : {MapFormat::kBinary, MapFormat::kFull}) {
    MapBytes bytes;
    bytes.version = kVersion;
    bytes.frame_id = kFrame;
    bytes.resolution_m = 0.05;
    bytes.format = f;
    bytes.bytes = {0, 1, 2, 255, 128};
    const std::vector<uint8_t> expected = bytes.bytes;
    rgbd_msg::MapReply m;
    to_msg(std::move(bytes), &m);
    MapBytes out;
    ASSERT_TRUE(from_msg(wire(m), &out).ok());
    EXPECT_EQ(out.format, f);
    EXPECT_EQ(out.bytes, expected);
    EXPECT_EQ(out.version.graph_version, kVersion.graph_version);
    EXPECT_EQ(out.frame_id, kFrame);
  }

  StepHeightAnswer step;
  step.version = kVersion;
  step.frame_id = kFrame;
  step.resolution_m = 0.02;
  step.pairs_compared = (1ull << 35) + 3;
  step.found = true;
  step.step_m = double{0.30f} - double{0.05f};
  step.low = {0.75, 0.65, double{0.05f}};
  step.high = {0.65, 0.65, double{0.30f}};
  const StepHeightAnswer st = reply_round_trip(step);
  EXPECT_EQ(st.version.map_version, kVersion.map_version);
  EXPECT_EQ(st.version.graph_version, kVersion.graph_version);
  EXPECT_EQ(st.resolution_m, 0.02);
  EXPECT_EQ(st.frame_id, kFrame);
  EXPECT_EQ(st.pairs_compared, step.pairs_compared);
  EXPECT_TRUE(st.found);
  EXPECT_EQ(st.step_m, step.step_m);
  EXPECT_EQ(st.low, step.low);
  EXPECT_EQ(st.high, step.high);
  const StepHeightAnswer nothing = reply_round_trip(StepHeightAnswer{});
  EXPECT_FALSE(nothing.found);
  EXPECT_EQ(nothing.pairs_compared, 0u);

  MapSummary summary;
  summary.version = kVersion;
  summary.frame_id = kFrame;
  summary.resolution_m = 0.01;
  summary.keyframes = 12;
  summary.tree_nodes = 98765;
  summary.memory_bytes = 1ull << 33;
  summary.reintegrations = 4;
  const MapSummary s = reply_round_trip(summary);
  EXPECT_EQ(s.keyframes, 12u);
  EXPECT_EQ(s.tree_nodes, 98765u);
  EXPECT_EQ(s.memory_bytes, 1ull << 33);
  EXPECT_EQ(s.reintegrations, 4u);
  EXPECT_EQ(s.resolution_m, 0.01);
  EXPECT_EQ(s.frame_id, kFrame);

  // A refusal names the frame as well.
  rgbd_msg::MapReply refusal;
  set_version(kVersion, 0.05, kFrame, &refusal);
  EXPECT_EQ(wire(refusal).frame_id(), kFrame);
}

TEST(WireMapQueries, RepliesNoServerSendsAreRefused) {
  rgbd_msg::MapReply points;
  rgbd_msg::PointOccupancy bad;
  bad.state(static_cast<rgbd_msg::Occupancy>(9));
  points.points().push_back(bad);
  PointsAnswer p;
  EXPECT_FALSE(from_msg(points, &p).ok());

  rgbd_msg::MapReply ray;
  ray.ray_result(static_cast<rgbd_msg::Occupancy>(3));
  RayAnswer r;
  EXPECT_FALSE(from_msg(ray, &r).ok());

  rgbd_msg::MapReply grid;
  grid.grid_cols(2);
  grid.grid_rows(2);
  grid.elevation().assign(4, 0.0f);
  grid.unknown_cells().assign(3, 0);
  ElevationAnswer g;
  const Status mismatch = from_msg(grid, &g);
  ASSERT_FALSE(mismatch.ok());
  EXPECT_NE(mismatch.error().find("grid size"), std::string::npos) << mismatch.error();
  // The per-column fields must match the grid as well.
  grid.unknown_cells().assign(4, 0);
  grid.elevation_bottom().assign(4, 0.0f);
  grid.occupied_voxels().assign(4, 1);
  grid.top_support().assign(4, 1);
  ASSERT_TRUE(from_msg(grid, &g).ok());
  grid.occupied_voxels().pop_back();
  EXPECT_FALSE(from_msg(grid, &g).ok());
  grid.occupied_voxels().assign(4, 1);
  grid.top_support().assign(5, 1);
  EXPECT_FALSE(from_msg(grid, &g).ok());
  grid.top_support().assign(4, 1);
  grid.elevation_bottom().clear();
  EXPECT_FALSE(from_msg(grid, &g).ok());
  grid.grid_cols(std::numeric_limits<uint32_t>::max());
  EXPECT_FALSE(from_msg(grid, &g).ok());

  // A step is found exactly when some pair was compared.
  rgbd_msg::MapReply step;
  step.step_found(true);
  StepHeightAnswer st;
  EXPECT_FALSE(from_msg(step, &st).ok());
  step.step_found(false);
  step.step_pairs(4);
  EXPECT_FALSE(from_msg(step, &st).ok());
  step.step_found(true);
  EXPECT_TRUE(from_msg(step, &st).ok());

  rgbd_msg::MapReply bytes;
  bytes.octomap_format(static_cast<rgbd_msg::MapFileFormat>(5));
  MapBytes b;
  EXPECT_FALSE(from_msg(std::move(bytes), &b).ok());
}

}  // namespace
}  // namespace rgbd::dds

// The walking robot's map as a foothold planner asks it: the SLAM core on
// the messor_tripod95 scene in the frame its robot description gives, its
// keyframes integrated into the OctoMap at their optimized map-frame poses
// (what slam_server and map_server do over DDS), and the elevation grid
// read against the mockup's known geometry: the floor at 0, the edge
// boards' top at 0.15 m, each within one voxel.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include <gtest/gtest.h>

#include "common/sim/synthetic_source.hpp"
#include "map_server/core/keyframe_cloud.hpp"
#include "map_server/core/map_config.hpp"
#include "map_server/core/occupancy_map.hpp"
#include "slam_server/core/slam_config.hpp"
#include "slam_server/core/slam_pipeline.hpp"

namespace rgbd {
namespace {

constexpr double kBoardTopM = 0.15;   // the mockup's edge boards (scene_catalogue.cpp)
constexpr double kBoardInnerM = 1.0;  // their inner faces at |x| or |y| = 1.0, 2 cm thick

TEST(MapFrameElevation, TheWalkingRobotsMapHasHeightsThatAreHeights) {
  auto config =
      slam::SlamConfig::load(std::string(RGBD_SOURCE_DIR) + "/deploy/config/slam_server.yaml");
  ASSERT_TRUE(config.ok()) << config.error();
  config->backend.threaded = false;
  config->frontend.loop_closure.threaded = false;
  auto map_config =
      map::MapConfig::load(std::string(RGBD_SOURCE_DIR) + "/deploy/config/map_server.yaml");
  ASSERT_TRUE(map_config.ok()) << map_config.error();

  SyntheticSource::Options options;
  // The hardest gait in the suite; RGBD_WALKING_SCENE picks another for a
  // figure (messor_tripod45, messor_crawl).
  const char* scene = std::getenv("RGBD_WALKING_SCENE");
  options.scene = scene ? scene : "messor_tripod95";
  options.frames = 300;
  options.seed = 1;
  auto source = SyntheticSource::open(options);
  ASSERT_TRUE(source.ok()) << source.error();
  const Trajectory groundtruth = (*source)->groundtruth();  // the scene: z up, mockup at z = 0
  const CameraIntrinsics camera = (*source)->camera();
  slam::SlamPipeline pipeline(*config, camera, false, *SyntheticSource::robot(options.scene));
  std::map<slam::KeyframeId, RgbdFrame> keyframes;
  for (;;) {
    SourceItem item = (*source)->next();
    if (item.kind != SourceItem::Kind::kFrame) break;
    const slam::FrameResult result = pipeline.process(item.frame);
    if (result.is_keyframe) keyframes[result.reference_keyframe] = item.frame;
  }
  ASSERT_TRUE(pipeline.finish().ok());
  const auto snapshot = pipeline.latest_snapshot();
  ASSERT_TRUE(snapshot);
  map::OccupancyMap map(*map_config);
  for (const auto& [id, frame] : keyframes) {
    auto cloud = map::make_keyframe_cloud(frame, camera, map_config->sensor);
    ASSERT_TRUE(cloud.ok()) << cloud.error();
    const Pose T_map_kf = pipeline.map_frame().T_map_camera(snapshot->T_world_kf.at(id));
    ASSERT_TRUE(map.insert_keyframe(static_cast<int64_t>(id), *cloud, T_map_kf).ok());
  }
  ASSERT_TRUE(map.wait_idle(120.0)) << "integration of " << keyframes.size() << " keyframes";

  // Where the map frame is in the scene (from the first frame: the truth
  // and the estimate of the same camera).
  const Pose T_scene_map =
      groundtruth.front().T_world_cam * pipeline.map_trajectory().front().T_world_cam.inverse();
  const double voxel = map_config->tree.resolution_m;
  ElevationQuery query;
  query.min_xy = Eigen::Vector2d(-3.0, -3.0);
  query.max_xy = Eigen::Vector2d(3.0, 3.0);
  query.cell_size_m = voxel;
  query.z_min = -0.5;
  query.z_max = 1.0;
  auto grid = map.elevation_grid(query);
  ASSERT_TRUE(grid.ok()) << grid.error();
  int floor_cells = 0, floor_ok = 0, board_cells = 0, board_ok = 0, unknown = 0;
  for (int row = 0; row < grid->rows; ++row) {
    for (int col = 0; col < grid->cols; ++col) {
      const ElevationCell& cell = grid->at(col, row);
      if (cell.state == Occupancy::kUnknown) ++unknown;
      if (cell.state != Occupancy::kOccupied) continue;
      const Eigen::Vector2d centre = grid->origin_xy + voxel * Eigen::Vector2d(col, row);
      // The cell's centre and the mockup's surface under it, in the scene.
      const Eigen::Vector3d in_scene = T_scene_map * Eigen::Vector3d(centre.x(), centre.y(), 0.0);
      const double ground_in_map =
          (T_scene_map.inverse() * Eigen::Vector3d(in_scene.x(), in_scene.y(), 0.0)).z();
      const double out = std::max(std::abs(in_scene.x()), std::abs(in_scene.y()));
      const double along = std::min(std::abs(in_scene.x()), std::abs(in_scene.y()));
      // Floor: the ring the robot walks, clear of the objects inside it
      // and of the corner boxes and the boards (a cell's margin).
      if (out > 0.45 + voxel && out < kBoardInnerM - voxel && along < 0.85) {
        ++floor_cells;
        if (std::abs(cell.top_z - ground_in_map) <= voxel) ++floor_ok;
      }
      // An edge board's top (away from the corners, where two meet): a
      // cell centred within half a cell of the board's middle holds part of it.
      if (std::abs(out - (kBoardInnerM + 0.01)) < 0.5 * voxel && along < 0.9) {
        ++board_cells;
        if (std::abs(cell.top_z - (ground_in_map + kBoardTopM)) <= voxel) ++board_ok;
      }
    }
  }
  std::printf(
      "%s map (%zu keyframes, %.2f m voxels): floor cells %d, %d at 0 +- a "
      "voxel; board cells %d, %d at %.2f m +- a voxel; %d unknown cells\n",
      options.scene.c_str(), keyframes.size(), voxel, floor_cells, floor_ok, board_cells, board_ok,
      kBoardTopM, unknown);
  ASSERT_GE(floor_cells, 100) << "the robot sees the floor it walks";
  ASSERT_GE(board_cells, 5) << "and the boards along its path";
  EXPECT_GE(floor_ok, 0.95 * floor_cells);
  EXPECT_GE(board_ok, 0.9 * board_cells);
  EXPECT_GT(unknown, 0) << "cells never seen are marked unknown";
}

}  // namespace
}  // namespace rgbd

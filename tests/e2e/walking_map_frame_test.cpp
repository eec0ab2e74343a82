// The walking robot in the frame its robot description gives (what
// slam_server --dataset does with the robot.yaml synth_rgbd writes, and
// the map server with the keyframes): the SLAM core on the messor_tripod95
// scene; the trajectory's up against the scene's gravity and the camera's
// height straight from it; the keyframes integrated into the OctoMap at
// their optimized map-frame poses and the elevation grid read against the
// mockup's known geometry: the floor at 0, the edge boards' top at 0.15 m,
// each within one voxel.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include <gtest/gtest.h>
#include <Eigen/SVD>

#include "clients/eval/trajectory_eval.hpp"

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

TEST(WalkingMapFrame, UpIsGravityAndTheMapsHeightsAreHeights) {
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

  // The map's up seen in the scene: the rotation that best takes the
  // estimated attitudes to the true ones (no positions involved).
  const Trajectory in_map = pipeline.map_trajectory();
  ASSERT_EQ(in_map.size(), groundtruth.size());
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  double height = 0.0;
  for (size_t i = 0; i < groundtruth.size(); ++i) {
    ASSERT_EQ(groundtruth[i].stamp_ns, in_map[i].stamp_ns);
    M += groundtruth[i].T_world_cam.linear() * in_map[i].T_world_cam.linear().transpose();
    height += in_map[i].T_world_cam.translation().z();
  }
  height /= static_cast<double>(in_map.size());
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d up = (svd.matrixU() * svd.matrixV().transpose()).col(2);
  const double up_error_deg =
      std::atan2(up.cross(Eigen::Vector3d::UnitZ()).norm(), up.z()) * 180.0 / M_PI;
  auto ate_world = eval::evaluate_ate(groundtruth, pipeline.trajectory());
  auto ate_map = eval::evaluate_ate(groundtruth, in_map);
  ASSERT_TRUE(ate_world.ok() && ate_map.ok());
  std::printf(
      "%s: map up %.3f deg from gravity, camera height %.4f m, ATE %.3f mm (in the first "
      "camera's frame %.3f mm)\n",
      options.scene.c_str(), up_error_deg, height, ate_map->stats.rmse * 1e3,
      ate_world->stats.rmse * 1e3);
  // messor_tripod95: 0.14 deg, 0.3966 m (the issue: within 0.5 deg, 1 cm).
  EXPECT_LT(up_error_deg, 0.5);
  EXPECT_NEAR(height, 0.40, 0.01);
  EXPECT_NEAR(ate_map->stats.rmse, ate_world->stats.rmse, 1e-6) << "a rigid change of frame";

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

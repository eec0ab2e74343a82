// End-to-end accuracy of the SLAM core with the shipped configuration, on the
// real TUM window and on the synthetic rotation sequence. The bounds are the
// issue's "must reach" figures; the note reports the measured values.
#include <cstdio>
#include <memory>

#include <gtest/gtest.h>

#include "clients/eval/trajectory_eval.hpp"
#include "common/sim/synthetic_source.hpp"
#include "common/sources/prefetching_source.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "common/tum_io.hpp"
#include "slam_server/core/slam_pipeline.hpp"
#include "tests/test_data.hpp"

namespace rgbd {
namespace {

// The shipped configuration with the back-end and the loop closer run in
// sequence: the same solves as threaded, but in the same order every run, so
// that the figures are exact and a bound has a real margin (the threaded
// figures, which vary from run to run, belong to the benchmarks).
slam::SlamConfig sequential_shipped_config() {
  auto config =
      slam::SlamConfig::load(std::string(RGBD_SOURCE_DIR) + "/deploy/config/slam_server.yaml");
  EXPECT_TRUE(config.ok()) << config.error();
  slam::SlamConfig sequential = config.ok() ? *config : slam::SlamConfig{};
  sequential.backend.threaded = false;
  sequential.frontend.loop_closure.threaded = false;
  return sequential;
}

struct RunResult {
  Trajectory trajectory;
  Trajectory map_trajectory;  // the same, the camera in the map frame
  slam::PipelineCounters counters;
  uint64_t bad_frames = 0;
};

RunResult run(std::unique_ptr<FrameSource> inner, RobotDescription robot = RobotDescription{}) {
  const CameraIntrinsics camera = inner->camera();
  PrefetchingSource source(std::move(inner), 8);
  slam::SlamPipeline pipeline(sequential_shipped_config(), camera, false, std::move(robot));
  RunResult out;
  for (;;) {
    SourceItem item = source.next();
    if (item.kind == SourceItem::Kind::kEnd) break;
    if (item.kind == SourceItem::Kind::kBadFrame) {
      ++out.bad_frames;
      continue;
    }
    pipeline.process(item.frame);
  }
  EXPECT_TRUE(pipeline.finish().ok());
  out.trajectory = pipeline.trajectory();
  out.map_trajectory = pipeline.map_trajectory();
  EXPECT_TRUE(pipeline.map_frame_status().ok()) << pipeline.map_frame_status().error();
  out.counters = pipeline.counters();
  return out;
}

TEST(SlamAccuracy, Fr1XyzWindowMeetsTheBounds) {
  RGBD_REQUIRE_DATA("rgbd_dataset_freiburg1_xyz/rgb.txt");
  const std::string folder = test::data_path("rgbd_dataset_freiburg1_xyz");
  auto source = TumFolderSource::open(folder);
  ASSERT_TRUE(source.ok()) << source.error();
  const RunResult result = run(std::move(*source));
  ASSERT_EQ(result.trajectory.size(), 200u) << "a pose for every frame";
  EXPECT_EQ(result.counters.lost, 0u);

  auto groundtruth = read_trajectory(folder + "/groundtruth.txt");
  ASSERT_TRUE(groundtruth.ok());
  auto ate = eval::evaluate_ate(*groundtruth, result.trajectory);
  auto rpe = eval::evaluate_rpe(*groundtruth, result.trajectory);
  ASSERT_TRUE(ate.ok() && rpe.ok());
  std::printf("fr1_xyz: ATE rmse %.2f mm, RPE/frame trans %.2f mm rot %.3f deg, keyframes %llu\n",
              ate->stats.rmse * 1e3, rpe->trans_m.rmse * 1e3, rpe->rot_deg.rmse,
              static_cast<unsigned long long>(result.counters.keyframes));
  EXPECT_EQ(ate->stats.count, 200u);
  // Sequential, the run is the same every time: 9.95 mm, 0.359 deg and
  // 5.10 mm per frame (the dense refinement took the last from 5.32). The
  // bounds leave about 5 % for another compiler's rounding; threaded runs
  // spread 9.9-10.3 mm and 0.358-0.365 deg.
  EXPECT_LE(ate->stats.rmse, 0.0105);
  EXPECT_LE(rpe->rot_deg.rmse, 0.375);
  EXPECT_LE(rpe->trans_m.rmse, 0.0054);
}

TEST(SlamAccuracy, SyntheticRotationMeetsTheBound) {
  SyntheticSource::Options options;
  options.scene = "rotation";
  options.frames = 300;
  options.seed = 1;
  options.noise = 0.001;
  auto source = SyntheticSource::open(options);
  ASSERT_TRUE(source.ok()) << source.error();
  const Trajectory groundtruth = (*source)->groundtruth();
  const RunResult result = run(std::move(*source));
  ASSERT_EQ(result.trajectory.size(), 300u);
  EXPECT_EQ(result.counters.lost, 0u);

  auto ate = eval::evaluate_ate(groundtruth, result.trajectory);
  ASSERT_TRUE(ate.ok());
  Trajectory still = groundtruth;
  for (StampedPose& p : still) p.T_world_cam = groundtruth.front().T_world_cam;
  auto static_ate = eval::evaluate_ate(groundtruth, still);
  ASSERT_TRUE(static_ate.ok());
  std::printf("rotation: ATE rmse %.2f mm (a camera that never moves: %.1f mm)\n",
              ate->stats.rmse * 1e3, static_ate->stats.rmse * 1e3);
  // Measured 0.35 mm, sequential (1.14 mm before the dense refinement).
  EXPECT_LE(ate->stats.rmse, 0.0010);
}

}  // namespace
}  // namespace rgbd

// Solve times at the scale of a long sequence: 200 keyframes, 5000 points,
// up to 200 measurements per keyframe, along a 340 degree arc.

#include <cstdio>

#include <gtest/gtest.h>

#include "slam_server/core/graph_optimizer.hpp"
#include "synthetic_world.hpp"

namespace rgbd::slam {
namespace {

TEST(GraphOptimizerScale, TwoHundredKeyframesFiveThousandPoints) {
  testing::WorldSpec spec;
  spec.num_keyframes = 200;
  spec.num_points = 5000;
  spec.arc_deg = 340.0;
  spec.max_measurements_per_kf = 200;
  const testing::SyntheticWorld world = testing::make_world(spec);
  PoseGraph graph = testing::to_graph(testing::make_updates(world, spec, testing::NoiseSpec{}));

  OptimizerConfig config;
  config.max_iterations = 10;
  const auto summary = optimize_graph(graph, config);
  ASSERT_TRUE(summary.ok()) << summary.error();
  const auto errors = testing::pose_errors(testing::poses_of(graph), world.T_world_kf);
  std::printf(
      "200 kf / %d features / %zu measurements: %d iterations, %.0f ms (%.0f ms per "
      "iteration), max error %.2f mm %.3f deg\n",
      summary->features, graph.measurements.size(), summary->iterations, summary->solve_ms,
      summary->solve_ms / std::max(1, summary->iterations), errors.max_translation_m * 1e3,
      errors.max_rotation_deg);
  EXPECT_LE(errors.max_translation_m, 0.01);
  EXPECT_LE(errors.max_rotation_deg, 0.3);
}

}  // namespace
}  // namespace rgbd::slam

// optimize_graph on the synthetic world: convergence, the gauge, a pure pose
// graph, gross outliers, degenerate inputs and the config loader.

#include <cstdio>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "slam_server/core/graph_optimizer.hpp"
#include "synthetic_world.hpp"

namespace rgbd::slam {
namespace {

using testing::kDegToRad;

struct Scenario {
  testing::WorldSpec world_spec;
  testing::NoiseSpec noise;
  testing::SyntheticWorld world;
  PoseGraph graph;
};

Scenario make_scenario(double outlier_fraction = 0.0) {
  Scenario s;
  s.noise.outlier_fraction = outlier_fraction;
  s.world = testing::make_world(s.world_spec);
  s.graph = testing::to_graph(testing::make_updates(s.world, s.world_spec, s.noise));
  return s;
}

TEST(GraphOptimizer, ConvergesOnTheSyntheticWorld) {
  Scenario s = make_scenario();
  const Pose gauge_before = s.graph.keyframes.at(0).T_world_kf;
  const auto before = testing::pose_errors(testing::poses_of(s.graph), s.world.T_world_kf);
  EXPECT_GT(before.max_translation_m, 0.04);

  OptimizerConfig config;
  config.max_iterations = 50;
  const auto summary = optimize_graph(s.graph, config);
  ASSERT_TRUE(summary.ok()) << summary.error();
  const auto after = testing::pose_errors(testing::poses_of(s.graph), s.world.T_world_kf);
  std::printf(
      "20 kf / 400 pts: %d residuals, %d iterations, cost %.4g -> %.4g, %.1f ms, "
      "max error %.2f mm %.3f deg\n",
      summary->residuals, summary->iterations, summary->initial_cost, summary->final_cost,
      summary->solve_ms, after.max_translation_m * 1e3, after.max_rotation_deg);
  EXPECT_LE(after.max_translation_m, 0.005);
  EXPECT_LE(after.max_rotation_deg, 0.2);
  EXPECT_LT(summary->final_cost, summary->initial_cost);
  EXPECT_EQ(summary->keyframes, 20);
  EXPECT_EQ(summary->fixed_keyframes, 1);
  EXPECT_EQ(summary->skipped_edges, 0);
  EXPECT_GT(summary->iterations, 0);
  EXPECT_EQ(summary->residuals,
            3 * static_cast<int>(s.graph.measurements.size()) - 3 * summary->skipped_features);
  // The gauge did not move at all.
  EXPECT_TRUE(s.graph.keyframes.at(0).T_world_kf.isApprox(gauge_before, 0.0));

  // Features moved towards the truth too: check their world positions.
  double max_feature_error = 0.0;
  for (const auto& [id, f] : s.graph.features) {
    const Eigen::Vector3d p_world = s.graph.keyframes.at(f.anchor).T_world_kf * f.p_anchor;
    max_feature_error = std::max(max_feature_error, (p_world - s.world.p_world[id]).norm());
  }
  EXPECT_LT(max_feature_error, 0.03);
}

TEST(GraphOptimizer, BothLinearSolversAgree) {
  Scenario a = make_scenario();
  Scenario b = make_scenario();
  OptimizerConfig config;
  config.max_iterations = 50;
  config.linear_solver = LinearSolver::kSparseSchur;
  ASSERT_TRUE(optimize_graph(a.graph, config).ok());
  config.linear_solver = LinearSolver::kSparseNormalCholesky;
  ASSERT_TRUE(optimize_graph(b.graph, config).ok());
  for (const auto& [id, kf] : a.graph.keyframes)
    EXPECT_LT(
        (kf.T_world_kf.translation() - b.graph.keyframes.at(id).T_world_kf.translation()).norm(),
        1e-5);
}

// Small problems solve the reduced camera system densely: the same exact
// step as the sparse factorisation, so the same solution.
TEST(GraphOptimizer, DenseAndSparseReducedSystemsAgree) {
  Scenario a = make_scenario();
  Scenario b = make_scenario();
  OptimizerConfig config;
  config.max_iterations = 50;
  ASSERT_GE(config.dense_schur_max_keyframes, 20);  // 20 keyframes: dense by default
  const auto dense = optimize_graph(a.graph, config);
  config.dense_schur_max_keyframes = 0;
  const auto sparse = optimize_graph(b.graph, config);
  ASSERT_TRUE(dense.ok()) << dense.error();
  ASSERT_TRUE(sparse.ok()) << sparse.error();
  EXPECT_EQ(dense->iterations, sparse->iterations);
  EXPECT_NEAR(dense->final_cost, sparse->final_cost, 1e-9 * sparse->final_cost);
  for (const auto& [id, kf] : a.graph.keyframes)
    EXPECT_LT(
        (kf.T_world_kf.translation() - b.graph.keyframes.at(id).T_world_kf.translation()).norm(),
        1e-9);
}

TEST(GraphOptimizer, SurvivesTenPercentGrossOutliers) {
  OptimizerConfig config;
  config.max_iterations = 100;
  double robust_error = 0.0;
  // The default scale and the paper's delta = 1.
  for (double delta : {2.0, 1.0}) {
    Scenario s = make_scenario(0.10);
    config.robust_loss_scale = delta;
    const auto summary = optimize_graph(s.graph, config);
    ASSERT_TRUE(summary.ok()) << summary.error();
    const auto after = testing::pose_errors(testing::poses_of(s.graph), s.world.T_world_kf);
    std::printf("10%% outliers, Cauchy %.1f: %d iterations, %.1f ms, max error %.2f mm %.3f deg\n",
                delta, summary->iterations, summary->solve_ms, after.max_translation_m * 1e3,
                after.max_rotation_deg);
    EXPECT_LE(after.max_translation_m, 0.005) << "delta " << delta;
    EXPECT_LE(after.max_rotation_deg, 0.2) << "delta " << delta;
    robust_error = std::max(robust_error, after.max_translation_m);
  }

  // Without the robust loss the same data is visibly worse.
  Scenario plain = make_scenario(0.10);
  config.robust_loss_scale = 0.0;
  ASSERT_TRUE(optimize_graph(plain.graph, config).ok());
  const auto least_squares =
      testing::pose_errors(testing::poses_of(plain.graph), plain.world.T_world_kf);
  std::printf("10%% outliers, plain least squares: max error %.2f mm %.3f deg\n",
              least_squares.max_translation_m * 1e3, least_squares.max_rotation_deg);
  EXPECT_GT(least_squares.max_translation_m, 5 * robust_error);
}

// Keyframes on the arc linked only by pose-to-pose edges: consecutive ones and
// every second one.
PoseGraph pose_graph_only(const std::vector<Pose>& truth, double sigma_t, double sigma_r_deg,
                          std::mt19937& rng) {
  PoseGraph graph;
  for (size_t i = 0; i < truth.size(); ++i) {
    GraphKeyframe kf;
    kf.id = static_cast<KeyframeId>(i);
    kf.fixed = i == 0;
    kf.T_world_kf = i == 0 ? truth[i] : testing::perturb(truth[i], 0.05, 3.0, rng);
    graph.keyframes[kf.id] = kf;
  }
  std::normal_distribution<double> normal(0.0, 1.0);
  Matrix6d information = Matrix6d::Identity();
  information.diagonal().head<3>().setConstant(1.0 / (sigma_t * sigma_t));
  const double sigma_r = sigma_r_deg * kDegToRad;
  information.diagonal().tail<3>().setConstant(1.0 / (sigma_r * sigma_r));
  for (size_t step : {1u, 2u}) {
    for (size_t i = 0; i + step < truth.size(); ++i) {
      PoseConstraint c;
      c.from = static_cast<KeyframeId>(i);
      c.to = static_cast<KeyframeId>(i + step);
      Pose noise = Pose::Identity();
      noise.translation() = sigma_t * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      const Eigen::Vector3d w = sigma_r * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      if (w.norm() > 0) noise.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).matrix();
      c.T_from_to = truth[i].inverse() * truth[i + step] * noise;
      c.information = information;
      graph.pose_constraints.push_back(c);
    }
  }
  return graph;
}

TEST(GraphOptimizer, PurePoseGraphRecoversExactConstraints) {
  const testing::SyntheticWorld world = testing::make_world({});
  std::mt19937 rng(3);
  PoseGraph graph = pose_graph_only(world.T_world_kf, 1e-9, 1e-9, rng);
  // The exact constraints have huge weights: test the geometry, not the loss.
  for (auto& c : graph.pose_constraints) c.information = Matrix6d::Identity();
  OptimizerConfig config;
  config.max_iterations = 50;
  config.function_tolerance = 1e-12;
  const auto summary = optimize_graph(graph, config);
  ASSERT_TRUE(summary.ok()) << summary.error();
  EXPECT_EQ(summary->features, 0);
  const auto after = testing::pose_errors(testing::poses_of(graph), world.T_world_kf);
  EXPECT_LT(after.max_translation_m, 1e-6);
  EXPECT_LT(after.max_rotation_deg, 1e-4);
}

TEST(GraphOptimizer, PurePoseGraphWithNoise) {
  const testing::SyntheticWorld world = testing::make_world({});
  std::mt19937 rng(4);
  PoseGraph graph = pose_graph_only(world.T_world_kf, 0.0005, 0.01, rng);
  OptimizerConfig config;
  config.max_iterations = 50;
  const auto summary = optimize_graph(graph, config);
  ASSERT_TRUE(summary.ok()) << summary.error();
  const auto after = testing::pose_errors(testing::poses_of(graph), world.T_world_kf);
  std::printf("pose graph, 0.5 mm / 0.01 deg edges: %d iterations, max error %.2f mm %.3f deg\n",
              summary->iterations, after.max_translation_m * 1e3, after.max_rotation_deg);
  EXPECT_LE(after.max_translation_m, 0.005);
  EXPECT_LE(after.max_rotation_deg, 0.2);
}

TEST(GraphOptimizer, SingleMeasurementFeaturesAndUnknownIdsAreHandled) {
  PoseGraph graph;
  graph.keyframes[0] = {0, 0, Pose::Identity(), true};
  GraphKeyframe second;
  second.id = 1;
  second.T_world_kf.translation() = Eigen::Vector3d(0.1, 0, 0);
  graph.keyframes[1] = second;
  // Feature 7: seen only by its anchor. It must not move nor break the solve.
  graph.features[7] = {7, 1, Eigen::Vector3d(0.5, 0.5, 2.0)};
  graph.measurements.push_back({1, 7, Eigen::Vector3d(0.4, 0.5, 2.0), Eigen::Matrix3d::Identity()});
  // A measurement of a feature that is not in the graph, and one by an unknown keyframe.
  graph.measurements.push_back({0, 99, Eigen::Vector3d(0, 0, 1), Eigen::Matrix3d::Identity()});
  graph.measurements.push_back({5, 7, Eigen::Vector3d(0, 0, 1), Eigen::Matrix3d::Identity()});
  const auto summary = optimize_graph(graph, OptimizerConfig{});
  ASSERT_TRUE(summary.ok()) << summary.error();
  EXPECT_EQ(summary->skipped_features, 1);
  EXPECT_EQ(summary->skipped_edges, 2);
  EXPECT_EQ(summary->residual_blocks, 0);
  EXPECT_EQ(graph.features.at(7).p_anchor, Eigen::Vector3d(0.5, 0.5, 2.0));
  EXPECT_EQ(graph.keyframes.at(1).T_world_kf.translation(), Eigen::Vector3d(0.1, 0, 0));
}

TEST(GraphOptimizer, EmptyGraphIsNotAnError) {
  PoseGraph graph;
  const auto summary = optimize_graph(graph, OptimizerConfig{});
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(summary->residual_blocks, 0);
}

TEST(GraphOptimizer, WithoutAFixedKeyframeTheSmallestIdHoldsTheGauge) {
  Scenario s = make_scenario();
  s.graph.keyframes.at(0).fixed = false;
  const Pose first = s.graph.keyframes.at(0).T_world_kf;
  OptimizerConfig config;
  config.max_iterations = 50;
  const auto summary = optimize_graph(s.graph, config);
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(summary->fixed_keyframes, 1);
  EXPECT_TRUE(s.graph.keyframes.at(0).T_world_kf.isApprox(first, 0.0));
}

TEST(OptimizerConfig, LoadsValidatesAndRejectsUnknownKeys) {
  {
    std::vector<std::string> errors;
    ConfigReader reader(YAML::Load("{max_iterations: 7, robust_loss_scale: 2.5, "
                                   "linear_solver: sparse_normal_cholesky, num_threads: 4, "
                                   "dense_schur_max_keyframes: 0}"),
                        "optimizer", &errors);
    OptimizerConfig config;
    config.load(reader);
    ASSERT_TRUE(config_status(errors).ok()) << config_status(errors).error();
    EXPECT_EQ(config.max_iterations, 7);
    EXPECT_EQ(config.robust_loss_scale, 2.5);
    EXPECT_EQ(config.linear_solver, LinearSolver::kSparseNormalCholesky);
    EXPECT_EQ(config.num_threads, 4);
    EXPECT_EQ(config.dense_schur_max_keyframes, 0);
  }
  {
    std::vector<std::string> errors;
    ConfigReader reader(YAML::Load("{max_iterations: 0, linear_solver: pcg, colour: red}"),
                        "optimizer", &errors);
    OptimizerConfig config;
    config.load(reader);
    EXPECT_EQ(errors.size(), 3u) << config_status(errors).error();
  }
  {
    std::vector<std::string> errors;
    ConfigReader reader(YAML::Load("{dense_schur_max_keyframes: -1}"), "optimizer", &errors);
    OptimizerConfig config;
    config.load(reader);
    ASSERT_EQ(errors.size(), 1u) << config_status(errors).error();
    EXPECT_NE(errors[0].find("dense_schur_max_keyframes"), std::string::npos) << errors[0];
  }
}

}  // namespace
}  // namespace rgbd::slam

// The Jacobians of the cost functors (analytic for the feature edges, AutoDiff
// for the pose edge) against central finite differences in the ambient
// parameters, and their residuals at known points.

#include <memory>
#include <random>
#include <vector>

#include <ceres/cost_function.h>
#include <gtest/gtest.h>

#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/feature_cost.hpp"
#include "slam_server/core/pose_block.hpp"
#include "slam_server/core/pose_constraint_cost.hpp"
#include "synthetic_world.hpp"

namespace rgbd::slam {
namespace {

using Blocks = std::vector<std::vector<double>>;

std::vector<double> block_of(const Pose& T) {
  const PoseBlock b = to_pose_block(T);
  return {b.begin(), b.end()};
}

std::vector<const double*> pointers(const Blocks& blocks) {
  std::vector<const double*> p;
  for (const auto& b : blocks) p.push_back(b.data());
  return p;
}

Eigen::VectorXd evaluate(const ceres::CostFunction& cost, const Blocks& blocks) {
  Eigen::VectorXd r(cost.num_residuals());
  EXPECT_TRUE(cost.Evaluate(pointers(blocks).data(), r.data(), nullptr));
  return r;
}

// Compares every Jacobian block of cost at blocks with central differences.
void expect_jacobians_match(const ceres::CostFunction& cost, const Blocks& blocks) {
  const int n_res = cost.num_residuals();
  const auto& sizes = cost.parameter_block_sizes();
  ASSERT_EQ(sizes.size(), blocks.size());
  std::vector<std::vector<double>> jac(blocks.size());
  std::vector<double*> jac_ptrs;
  for (size_t b = 0; b < blocks.size(); ++b) {
    jac[b].resize(n_res * sizes[b]);
    jac_ptrs.push_back(jac[b].data());
  }
  Eigen::VectorXd r(n_res);
  ASSERT_TRUE(cost.Evaluate(pointers(blocks).data(), r.data(), jac_ptrs.data()));

  for (size_t b = 0; b < blocks.size(); ++b) {
    for (int k = 0; k < sizes[b]; ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(blocks[b][k]));
      Blocks plus = blocks, minus = blocks;
      plus[b][k] += h;
      minus[b][k] -= h;
      const Eigen::VectorXd numeric = (evaluate(cost, plus) - evaluate(cost, minus)) / (2 * h);
      for (int i = 0; i < n_res; ++i) {
        const double analytic = jac[b][i * sizes[b] + k];  // row-major
        EXPECT_NEAR(analytic, numeric[i], 1e-6 * std::max(1.0, std::abs(analytic)))
            << "block " << b << " parameter " << k << " residual " << i;
      }
    }
  }
}

Eigen::Matrix3d random_information3(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Matrix3d A;
  for (int i = 0; i < 9; ++i) A.data()[i] = u(rng);
  return A * A.transpose() + 0.5 * Eigen::Matrix3d::Identity();
}

Matrix6d random_information6(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Matrix6d A;
  for (int i = 0; i < 36; ++i) A.data()[i] = u(rng);
  return A * A.transpose() + 0.5 * Matrix6d::Identity();
}

Pose random_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(0.1, 2.5);
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(angle(rng), testing::random_unit(rng)).toRotationMatrix();
  T.translation() = 1.5 * testing::random_unit(rng);
  return T;
}

TEST(FeatureCost, JacobianMatchesCentralDifferences) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Vector3d p_kf(0.3, -0.2, 2.1);
    std::unique_ptr<ceres::CostFunction> cost(make_feature_cost(p_kf, random_information3(rng)));
    ASSERT_EQ(cost->num_residuals(), 3);
    ASSERT_EQ(cost->parameter_block_sizes(), (std::vector<int32_t>{7, 7, 3}));
    const Blocks blocks{block_of(random_pose(rng)), block_of(random_pose(rng)), {0.4, 0.1, 1.7}};
    expect_jacobians_match(*cost, blocks);
  }
}

TEST(FeatureCost, ZeroAtTheTruthAndWhitened) {
  std::mt19937 rng(2);
  const Pose T_world_i = random_pose(rng), T_world_a = random_pose(rng);
  const Eigen::Vector3d p_a(0.2, 0.3, 2.0);
  const Eigen::Vector3d p_i = T_world_i.inverse() * (T_world_a * p_a);
  const Eigen::Matrix3d information = Eigen::Vector3d(4.0, 9.0, 16.0).asDiagonal();
  std::unique_ptr<ceres::CostFunction> cost(make_feature_cost(p_i, information));
  const Blocks truth{block_of(T_world_i), block_of(T_world_a), {p_a.x(), p_a.y(), p_a.z()}};
  EXPECT_LT(evaluate(*cost, truth).norm(), 1e-12);

  // Moving the point along the anchor's z by d moves it by R_ia d in frame i.
  Blocks moved = truth;
  moved[2][2] += 0.1;
  const Eigen::Vector3d expected =
      information.cwiseSqrt() *
      ((T_world_i.rotation().transpose() * T_world_a.rotation()) * Eigen::Vector3d(0, 0, 0.1));
  EXPECT_LT((evaluate(*cost, moved) - expected).norm(), 1e-12);
}

TEST(AnchorFeatureCost, JacobianAndAgreementWithTheGeneralEdge) {
  std::mt19937 rng(3);
  const Eigen::Matrix3d information = random_information3(rng);
  const Eigen::Vector3d p_kf(0.1, 0.2, 1.5);
  std::unique_ptr<ceres::CostFunction> anchor(make_anchor_feature_cost(p_kf, information));
  std::unique_ptr<ceres::CostFunction> general(make_feature_cost(p_kf, information));
  ASSERT_EQ(anchor->parameter_block_sizes(), (std::vector<int32_t>{3}));
  const std::vector<double> p_a{0.15, 0.1, 1.6};
  expect_jacobians_match(*anchor, {p_a});
  // i == a: the general edge with the same pose twice gives the same residual.
  const std::vector<double> pose = block_of(random_pose(rng));
  EXPECT_LT((evaluate(*anchor, {p_a}) - evaluate(*general, {pose, pose, p_a})).norm(), 1e-12);
}

TEST(PoseConstraintCost, JacobianMatchesCentralDifferences) {
  std::mt19937 rng(4);
  for (int trial = 0; trial < 5; ++trial) {
    std::unique_ptr<ceres::CostFunction> cost(
        make_pose_constraint_cost(random_pose(rng), random_information6(rng)));
    ASSERT_EQ(cost->num_residuals(), 6);
    ASSERT_EQ(cost->parameter_block_sizes(), (std::vector<int32_t>{7, 7}));
    expect_jacobians_match(*cost, {block_of(random_pose(rng)), block_of(random_pose(rng))});
  }
}

TEST(PoseConstraintCost, ResidualIsTranslationThenRotationVector) {
  std::mt19937 rng(5);
  const Pose T_world_from = random_pose(rng);
  const Pose T_from_to = random_pose(rng);
  const Matrix6d identity = Matrix6d::Identity();
  std::unique_ptr<ceres::CostFunction> cost(make_pose_constraint_cost(T_from_to, identity));
  const Pose T_world_to = T_world_from * T_from_to;
  EXPECT_LT(evaluate(*cost, {block_of(T_world_from), block_of(T_world_to)}).norm(), 1e-12);

  // Error E = T_from_to^-1 T_est: a small motion of "to" in its own frame.
  Pose E = Pose::Identity();
  E.translation() = Eigen::Vector3d(0.01, -0.02, 0.03);
  E.linear() = Eigen::AngleAxisd(1e-3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::VectorXd r = evaluate(*cost, {block_of(T_world_from), block_of(T_world_to * E)});
  EXPECT_LT((r.head<3>() - E.translation()).norm(), 1e-12);
  EXPECT_LT((r.tail<3>() - Eigen::Vector3d(0, 1e-3, 0)).norm(), 1e-9);

  // A quaternion of the opposite sign is the same rotation: the same residual.
  std::vector<double> flipped = block_of(T_world_to * E);
  for (int k = 0; k < 4; ++k) flipped[k] = -flipped[k];
  EXPECT_LT((evaluate(*cost, {block_of(T_world_from), flipped}) - r).norm(), 1e-12);
}

}  // namespace
}  // namespace rgbd::slam

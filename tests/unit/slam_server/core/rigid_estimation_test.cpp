#include "slam_server/core/rigid_estimation.hpp"

#include <random>

#include <gtest/gtest.h>

namespace rgbd::slam {
namespace {

Pose random_pose(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), t(-1.0, 1.0);
  Pose T = Pose::Identity();
  T.linear() = (Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(t(rng), t(rng), t(rng));
  return T;
}

Points3 random_points(std::mt19937& rng, int n) {
  std::uniform_real_distribution<double> xy(-1.5, 1.5), z(0.5, 4.0);
  Points3 p;
  for (int i = 0; i < n; ++i) p.emplace_back(xy(rng), xy(rng), z(rng));
  return p;
}

double rotation_error_deg(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

TEST(Umeyama, RecoversExactTransform) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 20; ++trial) {
    const Pose T = random_pose(rng);
    const Points3 src = random_points(rng, 30);
    Points3 dst;
    for (const auto& p : src) dst.push_back(T * p);
    auto estimate = estimate_rigid_umeyama(src, dst);
    ASSERT_TRUE(estimate.ok()) << estimate.error();
    EXPECT_LT((estimate->translation() - T.translation()).norm(), 1e-9);
    EXPECT_LT(rotation_error_deg(*estimate, T), 1e-7);
    EXPECT_NEAR(estimate->linear().determinant(), 1.0, 1e-12);
  }
}

TEST(Umeyama, NoisyPointsGiveSmallError) {
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0.0, 0.002);
  const Pose T = random_pose(rng);
  const Points3 src = random_points(rng, 500);
  Points3 dst;
  for (const auto& p : src)
    dst.push_back(T * p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  auto estimate = estimate_rigid_umeyama(src, dst);
  ASSERT_TRUE(estimate.ok());
  EXPECT_LT((estimate->translation() - T.translation()).norm(), 1e-3);
  EXPECT_LT(rotation_error_deg(*estimate, T), 0.05);
}

TEST(Umeyama, RejectsDegenerateInput) {
  Points3 two{{0, 0, 1}, {1, 0, 1}};
  EXPECT_FALSE(estimate_rigid_umeyama(two, two).ok());
  Points3 collinear{{0, 0, 1}, {1, 0, 1}, {2, 0, 1}, {3, 0, 1}};
  EXPECT_FALSE(estimate_rigid_umeyama(collinear, collinear).ok());
  Points3 a{{0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  Points3 b{{0, 0, 1}, {1, 0, 1}};
  EXPECT_FALSE(estimate_rigid_umeyama(a, b).ok());
}

TEST(Ransac, FindsTransformWithHalfOutliers) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.003);
  std::uniform_real_distribution<double> wild(-2.0, 2.0);
  const Pose T = random_pose(rng);
  const Points3 src = random_points(rng, 200);
  Points3 dst;
  std::vector<bool> is_inlier;
  for (size_t i = 0; i < src.size(); ++i) {
    const bool inlier = i % 2 == 0;
    is_inlier.push_back(inlier);
    dst.push_back(inlier ? T * src[i] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))
                         : Eigen::Vector3d(wild(rng), wild(rng), 2.0 + wild(rng)));
  }
  std::mt19937 ransac_rng(7);
  auto result = estimate_rigid_ransac(src, dst, RansacConfig{}, ransac_rng);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_LT((result->T_dst_src.translation() - T.translation()).norm(), 0.005);
  EXPECT_LT(rotation_error_deg(result->T_dst_src, T), 0.3);
  int true_inliers = 0;
  for (int i : result->inliers) true_inliers += is_inlier[i] ? 1 : 0;
  EXPECT_GE(true_inliers, 95);                                            // of 100
  EXPECT_LE(static_cast<int>(result->inliers.size()) - true_inliers, 3);  // few outliers let in
}

TEST(Ransac, ReportsFailureInsteadOfIdentity) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> wild(-2.0, 2.0);
  const Points3 src = random_points(rng, 100);
  Points3 dst;
  for (size_t i = 0; i < src.size(); ++i) dst.emplace_back(wild(rng), wild(rng), 2.0 + wild(rng));
  auto result = estimate_rigid_ransac(src, dst, RansacConfig{}, rng);
  EXPECT_FALSE(result.ok());
  EXPECT_EQ(result.error().rfind("ransac:", 0), 0u) << result.error();

  const Points3 few = random_points(rng, 5);
  auto too_few = estimate_rigid_ransac(few, few, RansacConfig{}, rng);
  EXPECT_FALSE(too_few.ok());
}

TEST(Ransac, SameSeedSameResult) {
  std::mt19937 data_rng(5);
  const Pose T = random_pose(data_rng);
  const Points3 src = random_points(data_rng, 100);
  Points3 dst;
  std::normal_distribution<double> noise(0.0, 0.01);
  for (const auto& p : src) dst.push_back(T * p + Eigen::Vector3d(noise(data_rng), 0, 0));
  std::mt19937 a(11), b(11);
  auto ra = estimate_rigid_ransac(src, dst, RansacConfig{}, a);
  auto rb = estimate_rigid_ransac(src, dst, RansacConfig{}, b);
  ASSERT_TRUE(ra.ok() && rb.ok());
  EXPECT_EQ(ra->inliers, rb->inliers);
  EXPECT_TRUE(ra->T_dst_src.isApprox(rb->T_dst_src, 0.0));
}

}  // namespace
}  // namespace rgbd::slam

// The depth-noise covariance against a Monte-Carlo estimate, its closed-form
// inverse, the VO edge information and the PSD square root.

#include <random>

#include <gtest/gtest.h>

#include "slam_server/core/depth_noise_model.hpp"

namespace rgbd::slam {
namespace {

CameraIntrinsics test_camera() {
  CameraIntrinsics c;
  c.fx = 525.0;
  c.fy = 520.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

TEST(DepthNoiseModel, CovarianceMatchesMonteCarlo) {
  const CameraIntrinsics camera = test_camera();
  DepthNoiseConfig config;
  // An image corner, so that the lateral terms and the x-z / y-z coupling matter.
  for (const auto& [u, v, z] : {std::tuple{600.0, 50.0, 3.0}, std::tuple{320.0, 240.0, 1.0},
                                std::tuple{40.0, 400.0, 4.5}}) {
    const auto covariance = point_covariance(camera, u, v, z, config);
    ASSERT_TRUE(covariance.ok()) << covariance.error();

    std::mt19937 rng(42);
    std::normal_distribution<double> normal(0.0, 1.0);
    const double sigma_z = config.depth_sigma_at_1m * z * z;
    const int n = 200000;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
    for (int k = 0; k < n; ++k) {
      const Eigen::Vector3d p =
          camera.backproject(u + config.pixel_sigma * normal(rng),
                             v + config.pixel_sigma * normal(rng), z + sigma_z * normal(rng));
      mean += p;
      second += p * p.transpose();
    }
    mean /= n;
    const Eigen::Matrix3d sample = second / n - mean * mean.transpose();
    // The model is the first-order propagation; x = (u - cx) z / fx has a
    // second-order term u*z whose share is (sigma_px / (u - cx))^2-small here.
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const double scale = std::sqrt(sample(i, i) * sample(j, j));
        EXPECT_NEAR((*covariance)(i, j), sample(i, j), 0.02 * scale)
            << "u=" << u << " v=" << v << " z=" << z << " entry " << i << "," << j;
      }
    EXPECT_NEAR(std::sqrt((*covariance)(2, 2)), sigma_z, 1e-12);
  }
}

TEST(DepthNoiseModel, InformationIsTheInverseCovariance) {
  const CameraIntrinsics camera = test_camera();
  DepthNoiseConfig config;
  config.depth_sigma_at_1m = 0.002;
  config.pixel_sigma = 0.7;
  const auto covariance = point_covariance(camera, 100.0, 400.0, 2.5, config);
  const auto information = point_information(camera, 100.0, 400.0, 2.5, config);
  ASSERT_TRUE(covariance.ok() && information.ok());
  EXPECT_LT((*covariance * *information - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_LT((*information - information->transpose()).norm(), 1e-9 * information->norm());

  // The camera-frame overload projects first and gives the same matrix.
  const Eigen::Vector3d p_cam = camera.backproject(100.0, 400.0, 2.5);
  const auto from_point = point_information(camera, p_cam, config);
  ASSERT_TRUE(from_point.ok());
  EXPECT_LT((*from_point - *information).norm(), 1e-6 * information->norm());
}

TEST(DepthNoiseModel, DepthSigmaGrowsWithTheSquareOfDepth) {
  const CameraIntrinsics camera = test_camera();
  const DepthNoiseConfig config;
  const auto near = point_covariance(camera, 319.5, 239.5, 1.0, config);
  const auto far = point_covariance(camera, 319.5, 239.5, 2.0, config);
  ASSERT_TRUE(near.ok() && far.ok());
  EXPECT_NEAR(std::sqrt((*near)(2, 2)), 0.0014, 1e-12);
  EXPECT_NEAR(std::sqrt((*far)(2, 2)), 4 * 0.0014, 1e-12);
}

TEST(DepthNoiseModel, RejectsBadInput) {
  const CameraIntrinsics camera = test_camera();
  const DepthNoiseConfig config;
  EXPECT_FALSE(point_covariance(camera, 10, 10, 0.0, config).ok());
  EXPECT_FALSE(point_information(camera, 10, 10, -1.0, config).ok());
  EXPECT_FALSE(point_information(camera, std::nan(""), 10, 1.0, config).ok());
  DepthNoiseConfig zero_sigma;
  zero_sigma.pixel_sigma = 0.0;
  EXPECT_FALSE(point_information(camera, 10, 10, 1.0, zero_sigma).ok());
  EXPECT_FALSE(point_information(camera, Eigen::Vector3d(0, 0, -1), config).ok());
}

TEST(VoEdgeInformation, ScalesWithInliersAndResidual) {
  const auto a = vo_edge_information(100, 0.01);
  const auto b = vo_edge_information(400, 0.01);
  const auto c = vo_edge_information(100, 0.02, 2.0);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  // sigma_t = 0.01 / sqrt(100) = 1 mm.
  EXPECT_NEAR((*a)(0, 0), 1e6, 1e-3);
  EXPECT_NEAR((*b)(0, 0), 4 * (*a)(0, 0), 1e-3);
  EXPECT_NEAR((*c)(0, 0), (*a)(0, 0) / 4, 1e-3);
  // Rotation levered by the spread: sigma_rot = sigma_t / spread.
  EXPECT_NEAR((*a)(3, 3), (*a)(0, 0), 1e-3);
  EXPECT_NEAR((*c)(3, 3), 4 * (*c)(0, 0), 1e-3);
  EXPECT_EQ((*a)(0, 1), 0.0);
  // A perfect fit is floored, not infinite.
  const auto perfect = vo_edge_information(100, 0.0);
  ASSERT_TRUE(perfect.ok());
  EXPECT_TRUE(perfect->allFinite());
  EXPECT_FALSE(vo_edge_information(2, 0.01).ok());
  EXPECT_FALSE(vo_edge_information(50, -1.0).ok());
}

TEST(InformationSqrt, SquaresBackAndClampsRoundOff) {
  Eigen::Matrix3d A;
  A << 4, 1, 0, 1, 3, 0.5, 0, 0.5, 2;
  const Eigen::Matrix3d S = information_sqrt<3>(A);
  EXPECT_LT((S.transpose() * S - A).norm(), 1e-12);
  // A rank-deficient matrix with a tiny negative eigenvalue from round-off.
  Eigen::Matrix3d B = Eigen::Vector3d(1.0, 1.0, -1e-17).asDiagonal();
  EXPECT_TRUE(information_sqrt<3>(B).allFinite());
}

}  // namespace
}  // namespace rgbd::slam

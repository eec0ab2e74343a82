#include "slam_server/core/pose_refinement.hpp"

#include <random>

#include <gtest/gtest.h>

#include "common/camera.hpp"
#include "slam_server/core/depth_noise_model.hpp"

namespace rgbd::slam {
namespace {

TEST(PoseRefinement, ConvergesFromPerturbedGuessAndRejectsOutliers) {
  std::mt19937 rng(21);
  const CameraIntrinsics camera = *camera_preset("synthetic");
  const DepthNoiseConfig noise_model{0.0014, 1.0};
  Pose T_world_cam = Pose::Identity();
  T_world_cam.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, 0.1).normalized()).toRotationMatrix();
  T_world_cam.translation() = Eigen::Vector3d(0.4, -0.2, 0.1);

  std::uniform_real_distribution<double> u(0, camera.width), v(0, camera.height), z(0.8, 3.5);
  std::normal_distribution<double> unit(0.0, 1.0);
  Points3 p_world, p_cam;
  Information3 information;
  std::vector<bool> is_outlier;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d truth = camera.backproject(u(rng), v(rng), z(rng));
    auto cov = point_covariance(camera, camera.project(truth).x(), camera.project(truth).y(),
                                truth.z(), noise_model);
    ASSERT_TRUE(cov.ok());
    const Eigen::Matrix3d L = cov->llt().matrixL();
    Eigen::Vector3d measured = truth + L * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
    const bool outlier = i % 10 == 0;
    if (outlier) measured += Eigen::Vector3d(0.3, -0.2, 0.5);
    is_outlier.push_back(outlier);
    p_world.push_back(T_world_cam * truth);
    p_cam.push_back(measured);
    information.push_back(cov->inverse());
  }
  Pose guess = T_world_cam;
  guess.translation() += Eigen::Vector3d(0.05, -0.03, 0.04);
  guess.linear() =
      guess.linear() * Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitY()).toRotationMatrix();

  auto refined = refine_pose(guess, p_world, p_cam, information, PoseRefinementConfig{});
  ASSERT_TRUE(refined.ok()) << refined.error();
  EXPECT_LT((refined->T_world_cam.translation() - T_world_cam.translation()).norm(), 0.002);
  const double angle =
      Eigen::AngleAxisd(refined->T_world_cam.linear().transpose() * T_world_cam.linear()).angle();
  EXPECT_LT(angle * 180.0 / M_PI, 0.1);
  for (size_t i = 0; i < is_outlier.size(); ++i) {
    if (is_outlier[i]) {
      EXPECT_FALSE(refined->inlier[i]) << "outlier " << i << " kept";
    }
  }
  EXPECT_GE(refined->inliers, 170);
}

TEST(PoseRefinement, APriorPullsThePoseByItsWeight) {
  const CameraIntrinsics camera = *camera_preset("synthetic");
  const DepthNoiseConfig noise_model{0.0014, 1.0};
  Points3 p_world, p_cam;
  Information3 information;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, camera.width), v(0, camera.height), z(0.8, 3.5);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d p = camera.backproject(u(rng), v(rng), z(rng));
    p_world.push_back(p);  // the camera is at the world origin
    p_cam.push_back(p);
    information.push_back(*point_information(camera, p, noise_model));
  }
  Pose elsewhere = Pose::Identity();
  elsewhere.translation() = Eigen::Vector3d(0.01, 0.0, 0.0);
  PosePrior prior;
  prior.T_cam_world = elsewhere.inverse();

  // Without weight the prior changes nothing; with overwhelming weight the
  // pose is the prior's; with the points' own weight it lies in between.
  const auto at_weight = [&](double w) {
    prior.information = Eigen::Matrix<double, 6, 6>::Identity() * w;
    auto refined =
        refine_pose(Pose::Identity(), p_world, p_cam, information, PoseRefinementConfig{}, &prior);
    EXPECT_TRUE(refined.ok()) << refined.error();
    return refined.ok() ? refined->T_world_cam.translation().x() : -1.0;
  };
  EXPECT_NEAR(at_weight(0.0), 0.0, 1e-9);
  EXPECT_NEAR(at_weight(1e12), 0.01, 1e-6);
  const double between = at_weight(1e6);
  EXPECT_GT(between, 0.0001);
  EXPECT_LT(between, 0.0099);
}

TEST(PoseRefinement, FailsWithTooFewMatches) {
  Points3 p{{0, 0, 1}, {1, 0, 2}, {0, 1, 3}};
  Information3 info(3, Eigen::Matrix3d::Identity());
  EXPECT_FALSE(refine_pose(Pose::Identity(), p, p, info, PoseRefinementConfig{}).ok());
}

}  // namespace
}  // namespace rgbd::slam

#pragma once

#include <vector>

#include <Eigen/Core>

#include "common/result.hpp"
#include "common/types.hpp"
#include "slam_server/core/rigid_estimation.hpp"

namespace rgbd::slam {

using Information3 = std::vector<Eigen::Matrix3d>;

struct PoseRefinementConfig {
  int max_iterations = 8;
  double huber_threshold = 2.5;  // on the whitened residual norm (sigmas)
  double outlier_chi2 = 16.0;    // whitened squared error beyond which a match is an outlier
  int min_matches = 12;
  // Below this share of the candidates kept as inliers, the guess and the
  // map disagree too much for either to be trusted: the refinement fails.
  double min_inlier_share = 0.0;
  // The same for a blurred frame, whose tracks may have slid together into a
  // consensus that is not the motion (the caller picks which applies).
  double blurred_min_inlier_share = 0.3;
};

struct PoseRefinementResult {
  Pose T_world_cam = Pose::Identity();
  std::vector<bool> inlier;  // per match
  int inliers = 0;
  double mean_chi2 = 0.0;  // over the inliers
};

// A Gaussian prior on the pose beside the point terms: the residual is the
// tangent (translation, rotation) of T_cam_world * prior^-1, weighted by
// information (the perturbation T_cam_world <- exp(delta) * T_cam_world).
struct PosePrior {
  Pose T_cam_world = Pose::Identity();
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
};

// Refines a camera pose against known world points measured in the camera
// frame: minimises sum rho(|L_i (T_cam_world p_world_i - p_cam_i)|^2) with
// L_i^T L_i = information_i (robust Huber, Gauss-Newton on SE(3)), starting
// from T_world_cam_guess. Fails when fewer than min_matches stay inliers.
Result<PoseRefinementResult> refine_pose(const Pose& T_world_cam_guess, const Points3& p_world,
                                         const Points3& p_cam, const Information3& information,
                                         const PoseRefinementConfig& config,
                                         const PosePrior* prior = nullptr);

// Exponential map of se(3) with (translation, rotation) ordering, first order
// in the coupling: precise enough for small Gauss-Newton steps.
Pose se3_exp(const Eigen::Matrix<double, 6, 1>& delta);

}  // namespace rgbd::slam

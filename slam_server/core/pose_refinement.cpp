#include "slam_server/core/pose_refinement.hpp"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

namespace rgbd::slam {

Pose se3_exp(const Eigen::Matrix<double, 6, 1>& delta) {
  Pose T = Pose::Identity();
  const Eigen::Vector3d omega = delta.tail<3>();
  const double angle = omega.norm();
  if (angle > 1e-12) T.linear() = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
  T.translation() = delta.head<3>();
  return T;
}

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

double chi2(const Pose& T_cam_world, const Eigen::Vector3d& p_w, const Eigen::Vector3d& p_c,
            const Eigen::Matrix3d& info) {
  const Eigen::Vector3d e = T_cam_world * p_w - p_c;
  return e.dot(info * e);
}

}  // namespace

Result<PoseRefinementResult> refine_pose(const Pose& T_world_cam_guess, const Points3& p_world,
                                         const Points3& p_cam, const Information3& information,
                                         const PoseRefinementConfig& config,
                                         const PosePrior* prior) {
  using R = Result<PoseRefinementResult>;
  const size_t n = p_world.size();
  if (p_cam.size() != n || information.size() != n)
    return R::failure("refine_pose: mismatched inputs");
  if (static_cast<int>(n) < config.min_matches)
    return R::failure("refine_pose: " + std::to_string(n) + " matches, need " +
                      std::to_string(config.min_matches));

  PoseRefinementResult result;
  result.inlier.assign(n, true);
  Pose T_cam_world = T_world_cam_guess.inverse();
  const double huber2 = config.huber_threshold * config.huber_threshold;

  for (int iteration = 0; iteration < config.max_iterations; ++iteration) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    // Outliers are re-classified every iteration after the first two, when the
    // pose is good enough for the test to mean something.
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d p = T_cam_world * p_world[i];
      const Eigen::Vector3d e = p - p_cam[i];
      const double c2 = e.dot(information[i] * e);
      if (iteration >= 2) result.inlier[i] = c2 < config.outlier_chi2;
      if (!result.inlier[i]) continue;
      const double w = c2 <= huber2 ? 1.0 : std::sqrt(huber2 / c2);
      // Perturbation T_cam_world <- exp(delta) * T_cam_world: dp/d(v, w) = [I, -[p]x].
      Eigen::Matrix<double, 3, 6> J;
      J.leftCols<3>().setIdentity();
      J.rightCols<3>() = -skew(p);
      const Eigen::Matrix<double, 6, 3> JtW = J.transpose() * information[i] * w;
      H.noalias() += JtW * J;
      b.noalias() -= JtW * e;
    }
    if (prior) {
      const Pose e = T_cam_world * prior->T_cam_world.inverse();
      Eigen::Matrix<double, 6, 1> r;
      const Eigen::AngleAxisd rotation(e.linear());
      r << e.translation(), rotation.angle() * rotation.axis();
      H += prior->information;
      b -= prior->information * r;
    }
    const Eigen::Matrix<double, 6, 1> delta = H.ldlt().solve(b);
    if (!delta.allFinite()) return R::failure("refine_pose: singular system");
    T_cam_world = se3_exp(delta) * T_cam_world;
    if (delta.norm() < 1e-7) break;
  }

  result.inliers = 0;
  double sum_chi2 = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double c2 = chi2(T_cam_world, p_world[i], p_cam[i], information[i]);
    result.inlier[i] = c2 < config.outlier_chi2;
    if (result.inlier[i]) {
      ++result.inliers;
      sum_chi2 += c2;
    }
  }
  if (result.inliers < config.min_matches)
    return R::failure("refine_pose: " + std::to_string(result.inliers) + " inliers, need " +
                      std::to_string(config.min_matches));
  if (result.inliers < config.min_inlier_share * static_cast<double>(n))
    return R::failure("refine_pose: " + std::to_string(result.inliers) + " inliers of " +
                      std::to_string(n) + " candidates");
  result.mean_chi2 = sum_chi2 / result.inliers;
  result.T_world_cam = T_cam_world.inverse();
  return result;
}

}  // namespace rgbd::slam

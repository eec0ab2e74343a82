// Depth noise and the image motion of a camera motion.
#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/core.hpp>

#include "common/sim/sensor_effects.hpp"
#include "common/sim/sim_random.hpp"

namespace rgbd {

using sim::mix_seed;
using sim::Rng;

namespace {

// Noise on one depth row, from the row's own stream (so the result does not
// depend on how rows are split between threads); one draw per pixel, 0
// pixels included, so a pixel's draw does not depend on the others' depth.
void add_row_noise(uint16_t* row, int cols, Rng& rng, double depth_units_per_metre,
                   double sigma_at_1m) {
  for (int u = 0; u < cols; ++u) {
    const double n = rng.normal();
    if (row[u] == 0) continue;
    const double z = row[u] / depth_units_per_metre;
    const double noisy = (z + sigma_at_1m * z * z * n) * depth_units_per_metre;
    row[u] = static_cast<uint16_t>(std::clamp(std::round(noisy), 1.0, 65535.0));
  }
}

}  // namespace

void add_depth_noise(cv::Mat& depth, double depth_units_per_metre, double sigma_at_1m,
                     uint64_t seed) {
  if (sigma_at_1m <= 0.0 || depth.empty() || depth.type() != CV_16UC1) return;
  cv::parallel_for_(cv::Range(0, depth.rows), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      Rng rng(mix_seed(seed, static_cast<uint64_t>(v)));
      add_row_noise(depth.ptr<uint16_t>(v), depth.cols, rng, depth_units_per_metre, sigma_at_1m);
    }
  });
}

namespace {

// The image flow T_prev_cur causes at a 16 x 12 grid of depth samples (pixel
// now minus pixel before), for the samples with depth in front of both views.
std::vector<Eigen::Vector2d> image_flow_samples(const CameraIntrinsics& camera,
                                                const cv::Mat& depth, double depth_units_per_metre,
                                                const Pose& T_prev_cur) {
  std::vector<Eigen::Vector2d> flows;
  flows.reserve(16 * 12);
  for (int k = 0; k < 16 * 12; ++k) {  // row by row: grid cell (gx, gy)
    const int gx = k % 16, gy = k / 16;
    const int u = (2 * gx + 1) * depth.cols / 32, v = (2 * gy + 1) * depth.rows / 24;
    const uint16_t raw = depth.at<uint16_t>(v, u);
    if (raw == 0) continue;
    const Eigen::Vector3d p_prev =
        T_prev_cur * camera.backproject(u, v, raw / depth_units_per_metre);
    if (p_prev.z() <= 0.05) continue;
    flows.push_back(Eigen::Vector2d(u, v) - camera.project(p_prev));
  }
  return flows;
}

}  // namespace

double image_motion_length(const CameraIntrinsics& camera, const cv::Mat& depth,
                           double depth_units_per_metre, const Pose& T_prev_cur) {
  const std::vector<Eigen::Vector2d> flows =
      image_flow_samples(camera, depth, depth_units_per_metre, T_prev_cur);
  double sum = 0.0;
  for (const Eigen::Vector2d& flow : flows) sum += flow.squaredNorm();
  return flows.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(flows.size()));
}

Eigen::Vector2d image_motion_direction(const CameraIntrinsics& camera, const cv::Mat& depth,
                                       double depth_units_per_metre, const Pose& T_prev_cur) {
  const std::vector<Eigen::Vector2d> flows =
      image_flow_samples(camera, depth, depth_units_per_metre, T_prev_cur);
  // Flow is sign-free for a blur: accumulate f f^T, take the main axis.
  Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector2d& flow : flows) scatter += flow * flow.transpose();
  const int samples = static_cast<int>(flows.size());
  if (samples == 0 || scatter.trace() / samples < 0.25 * 0.25) return {1.0, 0.0};
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(scatter);
  return solver.eigenvectors().col(1).normalized();
}

}  // namespace rgbd

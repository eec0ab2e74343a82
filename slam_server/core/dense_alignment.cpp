#include "slam_server/core/dense_alignment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "slam_server/core/frame_result.hpp"
#include "slam_server/core/pose_refinement.hpp"

namespace rgbd::slam {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kMinDepthM = 0.1;
constexpr double kHuber = 1.345;              // of a residual over its robust scale
constexpr double kMinPhotometricSigma = 0.5;  // grey levels: floors a perfect match
constexpr double kMinDepthSigma = 1e-4;       // m at 1 m
constexpr double kConvergedStep = 2e-5;       // m and rad: 0.02 mm, 0.001 deg
constexpr float kMaxDepthSlope = 0.05f;       // depth change per pixel over depth

using Vector6f = Eigen::Matrix<float, 6, 1>;

// Bilinear sample of a 3-channel image; the caller keeps (u, v) inside
// [0, cols - 1) x [0, rows - 1).
Eigen::Vector3f sample3(const cv::Mat& m, float u, float v) {
  const int x = static_cast<int>(u);
  const int y = static_cast<int>(v);
  const float a = u - x, b = v - y;
  const float* r0 = m.ptr<float>(y) + 3 * x;
  const float* r1 = m.ptr<float>(y + 1) + 3 * x;
  const float w00 = (1 - a) * (1 - b), w01 = a * (1 - b), w10 = (1 - a) * b, w11 = a * b;
  return {w00 * r0[0] + w01 * r0[3] + w10 * r1[0] + w11 * r1[3],
          w00 * r0[1] + w01 * r0[4] + w10 * r1[1] + w11 * r1[4],
          w00 * r0[2] + w01 * r0[5] + w10 * r1[2] + w11 * r1[5]};
}

// The value with its central differences, interleaved (CV_32FC3); the
// differences are NaN where a neighbour is NaN (unknown depth), 0 on the border.
cv::Mat with_gradients(const cv::Mat& m) {
  cv::Mat out(m.size(), CV_32FC3, cv::Scalar(0, 0, 0));
  for (int y = 0; y < m.rows; ++y) {
    const float* row = m.ptr<float>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < m.cols; ++x) o[3 * x] = row[x];
    if (y == 0 || y + 1 == m.rows) continue;
    const float* up = m.ptr<float>(y - 1);
    const float* down = m.ptr<float>(y + 1);
    for (int x = 1; x + 1 < m.cols; ++x) {
      o[3 * x + 1] = 0.5f * (row[x + 1] - row[x - 1]);
      o[3 * x + 2] = 0.5f * (down[x] - up[x]);
    }
  }
  return out;
}

// Half resolution: the mean of each 2x2 block; for depth only when all four
// are known and agree (a block across a depth edge is unknown).
cv::Mat half_gray(const cv::Mat& m) {
  cv::Mat out;
  cv::resize(m, out, cv::Size(m.cols / 2, m.rows / 2), 0, 0, cv::INTER_AREA);
  return out;
}

cv::Mat half_depth(const cv::Mat& m) {
  cv::Mat out(m.rows / 2, m.cols / 2, CV_32F);
  for (int y = 0; y < out.rows; ++y) {
    const float* r0 = m.ptr<float>(2 * y);
    const float* r1 = m.ptr<float>(2 * y + 1);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x) {
      const float a = r0[2 * x], b = r0[2 * x + 1], c = r1[2 * x], d = r1[2 * x + 1];
      const float lo = std::min({a, b, c, d}), hi = std::max({a, b, c, d});
      o[x] =
          (std::isfinite(a + b + c + d) && hi - lo < 0.03f * lo) ? 0.25f * (a + b + c + d) : kNaN;
    }
  }
  return out;
}

// The pinhole of a pyramid level (pixel centres: level pixel i covers
// full-resolution pixels 2^l i .. 2^l (i + 1) - 1).
DenseLevel pinhole_at(const CameraIntrinsics& camera, int level) {
  const double s = 1.0 / (1 << level);
  DenseLevel l;
  l.fx = camera.fx * s;
  l.fy = camera.fy * s;
  l.cx = (camera.cx + 0.5) * s - 0.5;
  l.cy = (camera.cy + 0.5) * s - 0.5;
  return l;
}

double robust_scale(std::vector<float>& abs_residuals, double floor) {
  if (abs_residuals.empty()) return floor;
  auto mid = abs_residuals.begin() + abs_residuals.size() / 2;
  std::nth_element(abs_residuals.begin(), mid, abs_residuals.end());
  return std::max(floor, 1.4826 * *mid);
}

double huber_weight(double normalized) {
  const double a = std::abs(normalized);
  return a <= kHuber ? 1.0 : kHuber / a;
}

// The row of d(residual)/d(tangent) for d(residual)/d(point) = g at point
// Y: [g, Y x g]. Written out: Eigen's vectorized 3-D cross product reads
// past a Vector3f (GCC 12 flags it).
Vector6f tangent_row(const Eigen::Vector3f& Y, const Eigen::Vector3f& g) {
  Vector6f j;
  j << g.x(), g.y(), g.z(), Y.y() * g.z() - Y.z() * g.y(), Y.z() * g.x() - Y.x() * g.z(),
      Y.x() * g.y() - Y.y() * g.x();
  return j;
}

}  // namespace

// One Gauss-Newton step's terms on one level.
struct DenseAligner::LevelStep {
  std::vector<float> photometric_r, depth_r;
  std::vector<Vector6f> photometric_j, depth_j;
  int valid = 0;  // points with a photometric residual

  void clear() {
    photometric_r.clear();
    depth_r.clear();
    photometric_j.clear();
    depth_j.clear();
    valid = 0;
  }
};

DenseAligner::DenseAligner(DenseAlignmentConfig config, const CameraIntrinsics& camera)
    : config_(std::move(config)) {
  const int s = 1 << config_.finest_level;
  const DenseLevel l = pinhole_at(camera, config_.finest_level);
  finest_ = camera;
  finest_.width = camera.width / s;
  finest_.height = camera.height / s;
  finest_.fx = l.fx;
  finest_.fy = l.fy;
  finest_.cx = l.cx;
  finest_.cy = l.cy;
  finest_.distortion = {0, 0, 0, 0, 0};
  const std::vector<double> d(camera.distortion.begin(), camera.distortion.end());
  cv::initUndistortRectifyMap(camera.camera_matrix(), d, cv::noArray(), finest_.camera_matrix(),
                              cv::Size(finest_.width, finest_.height), CV_32FC1, map_x_, map_y_);
}

DenseFrame DenseAligner::prepare(const cv::Mat& gray, const cv::Mat& depth_raw,
                                 double depth_units_per_metre, const Pose& T_color_depth) const {
  DenseFrame frame;
  frame.T_depth_color = T_color_depth.inverse();
  cv::Mat gray_f, depth_m;
  gray.convertTo(gray_f, CV_32F);
  depth_raw.convertTo(depth_m, CV_32F, 1.0 / depth_units_per_metre);
  depth_m.setTo(kNaN, depth_raw == 0);
  // Depth is not interpolated across the undistortion: nearest keeps edges.
  cv::Mat gray_level, depth_level;
  cv::remap(gray_f, gray_level, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  cv::remap(depth_m, depth_level, map_x_, map_y_, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
            cv::Scalar(kNaN));
  for (int l = 0; l < config_.levels; ++l) {
    if (l > 0) {
      gray_level = half_gray(gray_level);
      depth_level = half_depth(depth_level);
    }
    DenseLevel level = pinhole_at(finest_, l);
    level.gray_samples = with_gradients(gray_level);
    level.depth_samples = with_gradients(depth_level);
    frame.levels.push_back(std::move(level));
  }
  return frame;
}

DenseReference DenseAligner::reference(const DenseFrame& frame) const {
  DenseReference ref;
  const Pose T_color_depth = frame.T_depth_color.inverse();
  const double min_gradient_sq = config_.min_gradient * config_.min_gradient;
  for (const DenseLevel& l : frame.levels) {
    std::vector<DenseReference::Point> points;
    for (int y = 2; y + 2 < l.gray_samples.rows; ++y) {
      for (int x = 2; x + 2 < l.gray_samples.cols; ++x) {
        const float z = l.depth_samples.at<cv::Vec3f>(y, x)[0];
        if (!std::isfinite(z) || z < kMinDepthM || z > config_.max_depth_m) continue;
        const cv::Vec3f& grey = l.gray_samples.at<cv::Vec3f>(y, x);
        if (grey[1] * grey[1] + grey[2] * grey[2] < min_gradient_sq) continue;
        // Only the depth moves to the colour time; the pixel is the colour image's.
        const Eigen::Vector3d at_depth_time((x - l.cx) / l.fx * z, (y - l.cy) / l.fy * z, z);
        const double z_color = (T_color_depth * at_depth_time).z();
        if (z_color < kMinDepthM) continue;
        const Eigen::Vector3d p((x - l.cx) / l.fx * z_color, (y - l.cy) / l.fy * z_color, z_color);
        points.push_back({p.cast<float>(), grey[0]});
      }
    }
    if (static_cast<int>(points.size()) > config_.max_points) {
      // A regular subsample keeps the pixels spread over the image.
      std::vector<DenseReference::Point> kept;
      kept.reserve(config_.max_points);
      const double stride = static_cast<double>(points.size()) / config_.max_points;
      for (int i = 0; i < config_.max_points; ++i)
        kept.push_back(points[static_cast<size_t>(i * stride)]);
      points.swap(kept);
    }
    ref.levels.push_back(std::move(points));
  }
  return ref;
}

void DenseAligner::accumulate(const std::vector<DenseReference::Point>& points, const DenseLevel& l,
                              const Pose& T_depth_color, const Pose& T_cur_ref,
                              LevelStep& step) const {
  step.clear();
  const Eigen::Matrix3f R = T_cur_ref.linear().cast<float>();
  const Eigen::Vector3f t = T_cur_ref.translation().cast<float>();
  const Eigen::Matrix3f Rd = T_depth_color.linear().cast<float>();
  const Eigen::Vector3f td = T_depth_color.translation().cast<float>();
  const float fx = static_cast<float>(l.fx), fy = static_cast<float>(l.fy);
  const float cx = static_cast<float>(l.cx), cy = static_cast<float>(l.cy);
  const float max_u = l.gray_samples.cols - 2.f, max_v = l.gray_samples.rows - 2.f;
  for (const DenseReference::Point& point : points) {
    const Eigen::Vector3f Y = R * point.p + t;
    if (Y.z() < kMinDepthM) continue;
    const float inv_z = 1.f / Y.z();
    const float u = fx * Y.x() * inv_z + cx, v = fy * Y.y() * inv_z + cy;
    if (!(u >= 1.f && v >= 1.f && u < max_u && v < max_v)) continue;
    ++step.valid;
    // d(pixel)/d(point) chained with d(point)/d(tangent) = [I | -[Y]x].
    const auto chain = [&](float du, float dv) {
      const Eigen::Vector3f g(du * fx * inv_z, dv * fy * inv_z,
                              -(du * fx * Y.x() + dv * fy * Y.y()) * inv_z * inv_z);
      return tangent_row(Y, g);
    };
    const Eigen::Vector3f intensity = sample3(l.gray_samples, u, v);
    step.photometric_r.push_back(intensity[0] - point.intensity);
    step.photometric_j.push_back(chain(intensity[1], intensity[2]));
    if (!config_.geometric) continue;
    // The current depth was taken at the depth time: compare there.
    const Eigen::Vector3f Yd = Rd * Y + td;
    if (Yd.z() < kMinDepthM || Yd.z() > config_.max_depth_m) continue;
    const float ud = fx * Yd.x() / Yd.z() + cx, vd = fy * Yd.y() / Yd.z() + cy;
    if (!(ud >= 1.f && vd >= 1.f && ud < max_u && vd < max_v)) continue;
    const Eigen::Vector3f depth = sample3(l.depth_samples, ud, vd);
    const float z = depth[0], zx = depth[1], zy = depth[2];
    // Across a depth edge the interpolated depth and its slope are neither
    // surface: no geometric residual there.
    if (!std::isfinite(z + zx + zy) || std::abs(zx) + std::abs(zy) > kMaxDepthSlope * z) continue;
    // Structured-light noise grows with z^2: the residual is scaled to 1 m.
    const float scale = 1.f / (Yd.z() * Yd.z());
    Vector6f j = chain(zx, zy) - tangent_row(Y, Eigen::Vector3f::UnitZ());
    step.depth_r.push_back((z - Yd.z()) * scale);
    step.depth_j.push_back(j * scale);
  }
}

Result<DenseResult> DenseAligner::align(const DenseReference& reference, const DenseFrame& current,
                                        const Pose& T_cur_ref_guess) const {
  using R = Result<DenseResult>;
  if (reference.levels.size() != current.levels.size())
    return R::failure("dense: reference and frame have different pyramids");
  DenseResult result;
  Pose T = T_cur_ref_guess;
  LevelStep step;
  std::vector<float> scratch;
  for (int l = static_cast<int>(current.levels.size()) - 1; l >= 0; --l) {
    const auto& points = reference.levels[l];
    const DenseLevel& level = current.levels[l];
    for (int it = 0; it < config_.max_iterations; ++it) {
      accumulate(points, level, current.T_depth_color, T, step);
      if (step.photometric_r.size() < 6) return R::failure("dense: too few pixels in view");
      scratch.clear();
      for (float r : step.photometric_r) scratch.push_back(std::abs(r));
      const double sigma_i = robust_scale(scratch, kMinPhotometricSigma);
      scratch.clear();
      for (float r : step.depth_r) scratch.push_back(std::abs(r));
      const double sigma_z = robust_scale(scratch, kMinDepthSigma);
      Matrix6d H = Matrix6d::Zero();
      Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
      const auto add = [&](const std::vector<float>& r, const std::vector<Vector6f>& J,
                           double sigma) {
        Eigen::Matrix<float, 6, 6> Hf = Eigen::Matrix<float, 6, 6>::Zero();
        Vector6f bf = Vector6f::Zero();
        const float inv_var = static_cast<float>(1.0 / (sigma * sigma));
        for (size_t i = 0; i < r.size(); ++i) {
          const float w = static_cast<float>(huber_weight(r[i] / sigma)) * inv_var;
          Hf.selfadjointView<Eigen::Upper>().rankUpdate(J[i], w);
          bf += w * r[i] * J[i];
        }
        H += Hf.selfadjointView<Eigen::Upper>().toDenseMatrix().cast<double>();
        b += bf.cast<double>();
      };
      add(step.photometric_r, step.photometric_j, sigma_i);
      add(step.depth_r, step.depth_j, sigma_z);
      const Eigen::Matrix<double, 6, 1> xi = H.ldlt().solve(-b);
      if (!xi.allFinite()) return R::failure("dense: degenerate system");
      T = se3_exp(xi) * T;
      ++result.iterations;
      result.information = H;
      result.photometric_sigma = sigma_i;
      result.depth_sigma_at_1m = sigma_z;
      if (xi.squaredNorm() < kConvergedStep * kConvergedStep) break;
    }
  }
  result.points = step.valid;
  if (step.valid < config_.min_valid_share * reference.levels.front().size())
    return R::failure("dense: " + std::to_string(step.valid) + " of " +
                      std::to_string(reference.levels.front().size()) + " pixels in view");
  const Pose correction = T * T_cur_ref_guess.inverse();
  const double moved_m = correction.translation().norm();
  const double turned_deg = rotation_deg(correction);
  if (moved_m > config_.max_correction_m || turned_deg > config_.max_correction_deg)
    return R::failure("dense: moved " + std::to_string(moved_m * 1000) + " mm, " +
                      std::to_string(turned_deg) + " deg from the feature pose");
  result.T_cur_ref = T;
  return result;
}

}  // namespace rgbd::slam

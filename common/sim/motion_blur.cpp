// Motion blur of colour and depth along a line.
#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "common/sim/sensor_effects.hpp"

namespace rgbd {

namespace {

// filter2D (border replicated) with a sparse line kernel, in src's type.
// OpenCV filters kernels up to 11 x 11 directly, skipping zero taps (well
// under a millisecond here), but switches to a DFT above that, some 30x
// slower at 640 x 480; so larger kernels go in pieces of at most 11 x 11 on
// a padded float copy, summed.
cv::Mat filter_line(const cv::Mat& src, const cv::Mat& kernel) {
  constexpr int kPiece = 11;
  cv::Mat dst;
  if (kernel.rows <= kPiece && kernel.cols <= kPiece) {
    cv::filter2D(src, dst, -1, kernel, cv::Point(-1, -1), 0, cv::BORDER_REPLICATE);
    return dst;
  }
  const int cx = kernel.cols / 2, cy = kernel.rows / 2;
  cv::Mat padded;
  src.convertTo(padded, CV_32F);
  cv::copyMakeBorder(padded, padded, cy, cy, cx, cx, cv::BORDER_REPLICATE);
  cv::Mat sum(src.size(), CV_MAKETYPE(CV_32F, src.channels()), cv::Scalar::all(0));
  for (int y0 = 0; y0 < kernel.rows; y0 += kPiece) {
    for (int x0 = 0; x0 < kernel.cols; x0 += kPiece) {
      const cv::Rect rect(x0, y0, std::min(kPiece, kernel.cols - x0),
                          std::min(kPiece, kernel.rows - y0));
      const cv::Mat piece = kernel(rect).clone();
      if (cv::countNonZero(piece) == 0) continue;
      // Tap (x0 + i, y0 + j) reads padded(p + (x0 + i, y0 + j)): the piece
      // anchored at its corner, read at p + (x0, y0).
      cv::Mat part;
      cv::filter2D(padded, part, CV_32F, piece, cv::Point(0, 0), 0, cv::BORDER_REPLICATE);
      sum += part(cv::Rect(x0, y0, src.cols, src.rows));
    }
  }
  sum.convertTo(dst, src.type());
  return dst;
}

}  // namespace

void apply_motion_blur(cv::Mat& color, cv::Mat& depth, double length_px,
                       const Eigen::Vector2d& direction, DepthBlur depth_blur) {
  if (!(length_px > 0.0) || color.empty()) return;
  Eigen::Vector2d dir = direction.norm() > 1e-9 ? direction.normalized() : Eigen::Vector2d(1, 0);
  // Line kernel: the segment of length_px through the centre, splatted bilinearly.
  const int radius = static_cast<int>(std::ceil(0.5 * length_px)) + 1;
  cv::Mat kernel(2 * radius + 1, 2 * radius + 1, CV_32F, cv::Scalar(0));
  const int steps = static_cast<int>(std::ceil(4.0 * length_px)) + 1;
  for (int k = 0; k < steps; ++k) {
    const double s = steps == 1 ? 0.0 : (static_cast<double>(k) / (steps - 1) - 0.5) * length_px;
    const double x = radius + s * dir.x(), y = radius + s * dir.y();
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
    kernel.at<float>(y0, x0) += (1 - fx) * (1 - fy);
    kernel.at<float>(y0, x0 + 1) += fx * (1 - fy);
    kernel.at<float>(y0 + 1, x0) += (1 - fx) * fy;
    kernel.at<float>(y0 + 1, x0 + 1) += fx * fy;
  }
  kernel /= cv::sum(kernel)[0];
  color = filter_line(color, kernel);

  if (depth.empty() || depth.type() != CV_16UC1) return;
  cv::Mat z, valid, z_sum, w_sum;
  depth.convertTo(z, CV_32F);
  cv::compare(depth, 0, valid, cv::CMP_GT);
  valid.convertTo(valid, CV_32F, 1.0 / 255.0);
  z_sum = filter_line(z, kernel);
  w_sum = filter_line(valid, kernel);
  const bool drop = depth_blur == DepthBlur::kSmearAndDrop;
  constexpr float kDropChange = 0.1f;  // relative change of the mixed depth that loses the pixel
  for (int v = 0; v < depth.rows; ++v) {
    uint16_t* row = depth.ptr<uint16_t>(v);
    const float* zs = z_sum.ptr<float>(v);
    const float* ws = w_sum.ptr<float>(v);
    for (int u = 0; u < depth.cols; ++u) {
      if (ws[u] < 0.5f) {  // mostly invalid along the blur: no measurement
        row[u] = 0;
        continue;
      }
      const float mixed = zs[u] / ws[u];
      const float change = std::fabs(mixed - row[u]);
      if (drop && row[u] != 0 && change > kDropChange * row[u]) {
        row[u] = 0;
        continue;
      }
      // Only where foreground and background meet does the value change;
      // planar interiors (tiny relative change) keep their exact depth.
      if (row[u] == 0 || change > 0.01f * row[u])
        row[u] = static_cast<uint16_t>(std::clamp(std::lround(mixed), 1L, 65535L));
    }
  }
}

}  // namespace rgbd

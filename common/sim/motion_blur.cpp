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
// Adds to sum the part of the line filter that one piece of the kernel, at
// (x0, y0), contributes; a piece without taps adds nothing.
void add_kernel_piece(const cv::Mat& padded, const cv::Mat& kernel, int x0, int y0, int piece_size,
                      cv::Mat& sum) {
  const cv::Rect rect(x0, y0, std::min(piece_size, kernel.cols - x0),
                      std::min(piece_size, kernel.rows - y0));
  const cv::Mat piece = kernel(rect).clone();
  if (cv::countNonZero(piece) == 0) return;
  // Tap (x0 + i, y0 + j) reads padded(p + (x0 + i, y0 + j)): the piece
  // anchored at its corner, read at p + (x0, y0).
  cv::Mat part;
  cv::filter2D(padded, part, CV_32F, piece, cv::Point(0, 0), 0, cv::BORDER_REPLICATE);
  sum += part(cv::Rect(x0, y0, sum.cols, sum.rows));
}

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
  for (int y0 = 0; y0 < kernel.rows; y0 += kPiece)
    for (int x0 = 0; x0 < kernel.cols; x0 += kPiece)
      add_kernel_piece(padded, kernel, x0, y0, kPiece, sum);
  sum.convertTo(dst, src.type());
  return dst;
}

// Line kernel: the segment of length_px through the centre along the unit
// direction dir, splatted bilinearly, normalised to a sum of 1.
cv::Mat line_kernel(double length_px, const Eigen::Vector2d& dir) {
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
  return kernel;
}

// The blurred depth of a pixel whose own depth is own, from the kernel's
// sums of valid depths (z_sum) and of valid weights (w_sum) around it.
uint16_t blurred_depth(uint16_t own, float z_sum, float w_sum, bool drop) {
  constexpr float kDropChange = 0.1f;  // relative change of the mixed depth that loses the pixel
  if (w_sum < 0.5f) return 0;          // mostly invalid along the blur: no measurement
  const float mixed = z_sum / w_sum;
  const float change = std::fabs(mixed - own);
  if (drop && own != 0 && change > kDropChange * own) return 0;
  // Only where foreground and background meet does the value change;
  // planar interiors (tiny relative change) keep their exact depth.
  if (own == 0 || change > 0.01f * own)
    return static_cast<uint16_t>(std::clamp(std::lround(mixed), 1L, 65535L));
  return own;
}

// Depth (CV_16UC1) blurred by the kernel as DepthBlur says.
void blur_depth(cv::Mat& depth, const cv::Mat& kernel, DepthBlur depth_blur) {
  cv::Mat z, valid;
  depth.convertTo(z, CV_32F);
  cv::compare(depth, 0, valid, cv::CMP_GT);
  valid.convertTo(valid, CV_32F, 1.0 / 255.0);
  const cv::Mat z_sum = filter_line(z, kernel);
  const cv::Mat w_sum = filter_line(valid, kernel);
  const bool drop = depth_blur == DepthBlur::kSmearAndDrop;
  for (int v = 0; v < depth.rows; ++v) {
    uint16_t* row = depth.ptr<uint16_t>(v);
    const float* zs = z_sum.ptr<float>(v);
    const float* ws = w_sum.ptr<float>(v);
    for (int u = 0; u < depth.cols; ++u) row[u] = blurred_depth(row[u], zs[u], ws[u], drop);
  }
}

}  // namespace

void apply_motion_blur(cv::Mat& color, cv::Mat& depth, double length_px,
                       const Eigen::Vector2d& direction, DepthBlur depth_blur) {
  if (!(length_px > 0.0) || color.empty()) return;
  Eigen::Vector2d dir = direction.norm() > 1e-9 ? direction.normalized() : Eigen::Vector2d(1, 0);
  const cv::Mat kernel = line_kernel(length_px, dir);
  color = filter_line(color, kernel);
  if (depth.empty() || depth.type() != CV_16UC1) return;
  blur_depth(depth, kernel, depth_blur);
}

}  // namespace rgbd

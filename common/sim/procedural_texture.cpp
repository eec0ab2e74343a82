// The procedural textures of the synthetic scenes' faces.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "common/sim/sim_random.hpp"
#include "common/sim/synthetic_scene.hpp"

namespace rgbd {

using sim::kDeg;
using sim::kPi;
using sim::Rng;

namespace {

cv::Scalar hsv_to_bgr(double hue_deg, double saturation, double value) {
  const double h = std::fmod(std::fmod(hue_deg, 360.0) + 360.0, 360.0) / 60.0;
  const double c = value * saturation;
  const double x = c * (1.0 - std::fabs(std::fmod(h, 2.0) - 1.0));
  const double m = value - c;
  double r = 0, g = 0, b = 0;
  switch (static_cast<int>(h)) {
    case 0:
      r = c, g = x;
      break;
    case 1:
      r = x, g = c;
      break;
    case 2:
      g = c, b = x;
      break;
    case 3:
      g = x, b = c;
      break;
    case 4:
      r = x, b = c;
      break;
    default:
      r = c, b = x;
      break;
  }
  return cv::Scalar((b + m) * 255.0, (g + m) * 255.0, (r + m) * 255.0);
}

// Sub-texel coordinates for OpenCV's drawing functions (4 fractional bits).
constexpr int kShift = 4;
cv::Point fixed_point(double x, double y) {
  return cv::Point(static_cast<int>(std::lround(x * (1 << kShift))),
                   static_cast<int>(std::lround(y * (1 << kShift))));
}

// A rectangle of half length r about (cx, cy), turned by angle, of a random
// aspect.
void fill_rectangle(cv::Mat& tex, Rng& rng, double cx, double cy, double r, double angle,
                    const cv::Scalar& colour) {
  const double aspect = rng.uniform(0.25, 1.0);
  const double ca = std::cos(angle), sa = std::sin(angle);
  const double hx = r, hy = r * aspect;
  std::vector<cv::Point> pts;
  for (int k = 0; k < 4; ++k) {
    const double px = (k == 0 || k == 3 ? -hx : hx), py = (k < 2 ? -hy : hy);
    pts.push_back(fixed_point(cx + ca * px - sa * py, cy + sa * px + ca * py));
  }
  cv::fillConvexPoly(tex, pts, colour, cv::LINE_AA, kShift);
}

// A polygon of 3-7 corners at jittered angles and radii about (cx, cy).
void fill_irregular_polygon(cv::Mat& tex, Rng& rng, double cx, double cy, double r, double angle,
                            const cv::Scalar& colour) {
  const int n = 3 + rng.below(5);
  std::vector<cv::Point> pts;
  for (int k = 0; k < n; ++k) {
    const double a = angle + 2.0 * kPi * (k + rng.uniform(-0.3, 0.3)) / n;
    const double rr = r * rng.uniform(0.35, 1.2);
    pts.push_back(fixed_point(cx + rr * std::cos(a), cy + rr * std::sin(a)));
  }
  const cv::Point* poly = pts.data();
  const int count = n;
  cv::fillPoly(tex, &poly, &count, 1, colour, cv::LINE_AA, kShift);
}

void draw_random_shape(cv::Mat& tex, Rng& rng, double size, double base_hue) {
  const double cx = rng.uniform(-size, tex.cols + size);
  const double cy = rng.uniform(-size, tex.rows + size);
  const double r = 0.5 * size * rng.uniform(0.6, 1.25);
  // Half the shapes take the surface's own hues, half any colour; the value
  // spans the whole range so that neighbouring shapes contrast.
  const bool own_hue = rng.uniform() < 0.5;
  const double hue = own_hue ? base_hue + rng.uniform(-25.0, 25.0) : rng.uniform(0.0, 360.0);
  const cv::Scalar colour =
      hsv_to_bgr(hue, rng.uniform(0.05, own_hue ? 0.6 : 0.75), rng.uniform(0.08, 0.97));
  const double angle = rng.uniform(0.0, 2.0 * kPi);
  const int kind = rng.below(10);
  if (kind <= 1) {  // rectangle, rotated, any aspect: four sharp corners
    fill_rectangle(tex, rng, cx, cy, r, angle, colour);
  } else if (kind <= 3) {  // irregular polygon with 3-7 corners, often concave
    fill_irregular_polygon(tex, rng, cx, cy, r, angle, colour);
  } else if (kind <= 5) {  // disc: a blob
    cv::circle(tex, fixed_point(cx, cy), static_cast<int>(r * (1 << kShift)), colour, cv::FILLED,
               cv::LINE_AA, kShift);
  } else if (kind == 6) {  // ellipse
    cv::ellipse(tex, fixed_point(cx, cy),
                cv::Size(static_cast<int>(r * (1 << kShift)),
                         static_cast<int>(r * rng.uniform(0.3, 0.9) * (1 << kShift))),
                angle / kDeg, 0, 360, colour, cv::FILLED, cv::LINE_AA, kShift);
  } else if (kind == 7) {  // ring
    const int thickness = std::max(1, static_cast<int>(r * rng.uniform(0.15, 0.4)));
    cv::circle(tex, fixed_point(cx, cy), static_cast<int>(r * (1 << kShift)), colour, thickness,
               cv::LINE_AA, kShift);
  } else {  // bar or stroke: line ends and crossings are corners too
    const double len = r * rng.uniform(1.0, 2.5);
    const int thickness = std::max(1, static_cast<int>(r * rng.uniform(0.1, 0.35)));
    cv::line(tex, fixed_point(cx - len * std::cos(angle), cy - len * std::sin(angle)),
             fixed_point(cx + len * std::cos(angle), cy + len * std::sin(angle)), colour, thickness,
             cv::LINE_AA, kShift);
  }
}

// A grid of gw x gh random colours within +-amplitude, mostly grey (a
// shared value per cell plus 30 % per channel).
cv::Mat random_grid(Rng& rng, int gw, int gh, double amplitude) {
  cv::Mat grid(gh, gw, CV_32FC3);
  for (int i = 0; i < gw * gh; ++i) {  // row by row
    cv::Vec3f& cell = grid.at<cv::Vec3f>(i / gw, i % gw);
    const float common = static_cast<float>(rng.uniform(-1.0, 1.0));
    for (int c = 0; c < 3; ++c)
      cell[c] = static_cast<float>(amplitude * (0.7 * common + 0.3 * rng.uniform(-1, 1)));
  }
  return grid;
}

// One octave of the colour noise (width x height, CV_32FC3): a random grid
// of cells of that size, upsampled (cubic) and cropped at a random offset so
// that octaves do not align.
cv::Mat noise_octave(Rng& rng, int width, int height, double cell, double amplitude) {
  const int gw = static_cast<int>(std::ceil(width / cell)) + 2;
  const int gh = static_cast<int>(std::ceil(height / cell)) + 2;
  const cv::Mat grid = random_grid(rng, gw, gh, amplitude);
  cv::Mat up;
  cv::resize(grid, up, cv::Size(), cell, cell, cv::INTER_CUBIC);
  const int ox = rng.below(std::max(1, up.cols - width));
  const int oy = rng.below(std::max(1, up.rows - height));
  return up(cv::Rect(ox, oy, width, height));
}

}  // namespace

cv::Mat make_procedural_texture(int width, int height, uint64_t seed, double min_feature,
                                double max_feature) {
  width = std::max(width, 2);
  height = std::max(height, 2);
  min_feature = std::max(min_feature, 1.5);
  max_feature = std::max(max_feature, min_feature);
  Rng rng(seed);
  const double base_hue = rng.uniform(0.0, 360.0);
  const cv::Scalar base = hsv_to_bgr(base_hue, rng.uniform(0.15, 0.6), rng.uniform(0.35, 0.75));

  // Background: colour noise, octaves from the largest feature size down, so
  // that no area is flat even where the shapes leave gaps.
  cv::Mat noise(height, width, CV_32FC3, cv::Scalar::all(0));
  double amplitude = 45.0;
  for (double cell = 2.0 * max_feature; cell >= 3.0; cell *= 0.5, amplitude *= 0.65)
    noise += noise_octave(rng, width, height, cell, amplitude);
  noise += cv::Scalar(base[0], base[1], base[2]);
  cv::Mat tex;
  noise.convertTo(tex, CV_8UC3);

  // Dead leaves: shapes from large to small, a scale-invariant count per size
  // (n ~ area / size^2), like the statistics of natural images.
  constexpr double kDensity = 0.45;
  constexpr double kSmallShapeFalloff = 0.8;
  constexpr double kScaleStep = 0.75;
  for (double size = max_feature; size >= min_feature; size *= kScaleStep) {
    // Small shapes cover less than large ones, so that large shapes stay
    // visible under the fine detail (pure scale invariance looks like confetti).
    const double coverage = kDensity * std::pow(size / max_feature, kSmallShapeFalloff);
    const int count = static_cast<int>(std::lround(coverage * width * height / (size * size))) + 1;
    for (int k = 0; k < count; ++k) draw_random_shape(tex, rng, size, base_hue);
  }
  return tex;
}

}  // namespace rgbd

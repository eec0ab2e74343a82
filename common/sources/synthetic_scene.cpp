#include "common/sources/synthetic_scene.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

namespace rgbd {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// SplitMix64: tiny, fast and the same on every platform and standard library
// (std::normal_distribution is not), so a seed means the same scene everywhere.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next_u64() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int below(int n) { return static_cast<int>(uniform() * n) % n; }
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = std::max(uniform(), 1e-300);
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * kPi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * kPi * u2);
  }

 private:
  uint64_t state_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

// Independent stream seeds from one seed (one per face, row, frame).
uint64_t mix_seed(uint64_t seed, uint64_t salt) {
  Rng rng(seed ^ (salt * 0xD1B54A32D192ED03ULL + 0x8CB92BA72F3D8DD7ULL));
  return rng.next_u64();
}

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
    const double aspect = rng.uniform(0.25, 1.0);
    const double ca = std::cos(angle), sa = std::sin(angle);
    const double hx = r, hy = r * aspect;
    std::vector<cv::Point> pts;
    for (int k = 0; k < 4; ++k) {
      const double px = (k == 0 || k == 3 ? -hx : hx), py = (k < 2 ? -hy : hy);
      pts.push_back(fixed_point(cx + ca * px - sa * py, cy + sa * px + ca * py));
    }
    cv::fillConvexPoly(tex, pts, colour, cv::LINE_AA, kShift);
  } else if (kind <= 3) {  // irregular polygon with 3-7 corners, often concave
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

// ---------------------------------------------------------------- rendering

// One box as seen from this frame's camera.
struct FrameBox {
  Eigen::Matrix3d M;           // direction camera -> box frame
  Eigen::Vector3d o;           // camera centre in the box frame
  Eigen::Vector3d h;           // half extents
  Eigen::Vector3d light;       // light position in the box frame
  Eigen::Vector3d centre_cam;  // bounding sphere in the camera frame
  double radius = 0.0;
  bool inside = false;
  // Bounds of the projected corners (normalised image plane) and of their
  // z-depth; valid when every corner lies in front of the camera.
  bool projected = false;
  double x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  double z_min = 0.0;
};

struct Hit {
  double t = std::numeric_limits<double>::infinity();  // = z-depth, as d_cam.z = 1
  int box = -1;
  int face = 0;
  Eigen::Vector3d d_box;  // ray direction in the box frame
};

// Ray o + t d (box frame) against the box; face = 2 * axis + (positive side).
inline bool intersect(const FrameBox& b, const Eigen::Vector3d& d, double* t_hit, int* face) {
  double t_near = -std::numeric_limits<double>::infinity();
  double t_far = std::numeric_limits<double>::infinity();
  int face_near = 0, face_far = 0;
  for (int i = 0; i < 3; ++i) {
    if (std::fabs(d[i]) < 1e-12) {
      if (b.o[i] < -b.h[i] || b.o[i] > b.h[i]) return false;
      continue;
    }
    const double inv = 1.0 / d[i];
    double t1 = (-b.h[i] - b.o[i]) * inv;
    double t2 = (b.h[i] - b.o[i]) * inv;
    const bool positive = d[i] > 0;
    if (!positive) std::swap(t1, t2);
    if (t1 > t_near) t_near = t1, face_near = 2 * i + (positive ? 0 : 1);
    if (t2 < t_far) t_far = t2, face_far = 2 * i + (positive ? 1 : 0);
  }
  if (t_near > t_far) return false;
  constexpr double kEps = 1e-9;
  if (b.inside) {
    if (t_far <= kEps) return false;
    *t_hit = t_far;
    *face = face_far;
  } else {
    if (t_near <= kEps) return false;
    *t_hit = t_near;
    *face = face_near;
  }
  return true;
}

// Candidates are sorted: solid boxes by nearest possible depth (so the search
// stops once the best hit is nearer than the next box can be), rooms last.
// rooms_enclose: every solid box lies inside every room, so a box hit hides the rooms.
inline Hit cast_ray(const std::vector<FrameBox>& boxes, const int* candidates, int count,
                    const Eigen::Vector3d& d_cam, bool rooms_enclose) {
  Hit best;
  for (int k = 0; k < count; ++k) {
    const FrameBox& b = boxes[candidates[k]];
    if (b.inside && rooms_enclose && best.box >= 0) break;
    if (!b.inside && b.z_min >= best.t) continue;
    const Eigen::Vector3d d = b.M * d_cam;
    double t;
    int face;
    if (intersect(b, d, &t, &face) && t < best.t) {
      best.t = t;
      best.box = candidates[k];
      best.face = face;
      best.d_box = d;
    }
  }
  return best;
}

// Texture axes of a face: the two box axes other than its normal's.
inline int face_axis_u(int axis) {
  return axis == 0 ? 1 : 0;
}
inline int face_axis_v(int axis) {
  return axis == 2 ? 1 : 2;
}

// log2 to ~0.01, enough to pick a mip level, at a fraction of std::log2's cost.
inline float fast_log2(float x) {
  if (!(x > 1e-30f)) return -100.0f;
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  const int exponent = static_cast<int>((bits >> 23) & 255) - 127;
  bits = (bits & 0x007FFFFFu) | 0x3F800000u;  // mantissa as a float in [1, 2)
  float m;
  std::memcpy(&m, &bits, sizeof m);
  const float t = m - 1.0f;  // log2(1 + t) for t in [0, 1)
  return static_cast<float>(exponent) + t * (1.4425449f + t * (-0.7181452f + t * 0.2755610f));
}

// A mip level as raw memory, so the per-pixel lookup touches no cv::Mat.
struct Level {
  const uint8_t* data = nullptr;
  size_t step = 0;
  int w = 0, h = 0;
};
constexpr int kMaxLevels = 16;
struct FaceView {
  std::array<Level, kMaxLevels> levels;
  int count = 0;
  float inv_texel = 1.0f;
};

inline int floor_to_int(float x) {
  const int i = static_cast<int>(x);
  return x < static_cast<float>(i) ? i - 1 : i;
}

inline void bilinear(const Level& m, float u, float v, float out[3]) {
  // Texel centres sit at integer + 0.5; the border texel repeats.
  const float x = u - 0.5f, y = v - 0.5f;
  const int x0 = floor_to_int(x), y0 = floor_to_int(y);
  const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
  const int xa = 3 * std::clamp(x0, 0, m.w - 1), xb = 3 * std::clamp(x0 + 1, 0, m.w - 1);
  const uint8_t* ra = m.data + m.step * std::clamp(y0, 0, m.h - 1);
  const uint8_t* rb = m.data + m.step * std::clamp(y0 + 1, 0, m.h - 1);
  for (int c = 0; c < 3; ++c) {
    const float top = ra[xa + c] + fx * static_cast<float>(ra[xb + c] - ra[xa + c]);
    const float bottom = rb[xa + c] + fx * static_cast<float>(rb[xb + c] - rb[xa + c]);
    out[c] = top + fy * (bottom - top);
  }
}

constexpr float kAmbient = 0.75f;
constexpr float kDiffuse = 0.3f;
constexpr float kFalloff = 0.04f;  // 1 / (1 + k d^2) attenuation of the point light
constexpr float kBackground = 40.0f;
constexpr int kDetailSize = 512;      // texels, a power of two (wrapped with a mask)
constexpr float kDetailScale = 4.0f;  // detail texels per face texel
constexpr float kDetailGain = 0.45f;  // contrast of the detail at full strength

// Grey value of a wrapped power-of-two texture level, bilinear.
inline float bilinear_wrapped(const Level& m, float u, float v) {
  const float x = u - 0.5f, y = v - 0.5f;
  const int x0 = floor_to_int(x), y0 = floor_to_int(y);
  const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
  const int mask_x = m.w - 1, mask_y = m.h - 1;
  const uint8_t* ra = m.data + m.step * (y0 & mask_y);
  const uint8_t* rb = m.data + m.step * ((y0 + 1) & mask_y);
  const int xa = x0 & mask_x, xb = (x0 + 1) & mask_x;
  const float top = ra[xa] + fx * static_cast<float>(ra[xb] - ra[xa]);
  const float bottom = rb[xa] + fx * static_cast<float>(rb[xb] - rb[xa]);
  return top + fy * (bottom - top);
}

// A box standing on its base, turned by yaw_deg about the vertical; bit f of
// `hidden` hides face f (index 2 * axis + positive side).
TexturedBox upright_box(const Eigen::Vector3d& centre, const Eigen::Vector3d& half, double yaw_deg,
                        double texel_m, int hidden, bool inside) {
  TexturedBox box;
  box.T_world_box = Pose::Identity();
  box.T_world_box.translation() = centre;
  box.T_world_box.linear() =
      Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  box.half_extents_m = half;
  box.inside = inside;
  box.texel_m = texel_m;
  for (int f = 0; f < 6; ++f) box.hidden_faces[f] = (hidden >> f) & 1;
  return box;
}

}  // namespace

// ------------------------------------------------------------------ textures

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
  for (double cell = 2.0 * max_feature; cell >= 3.0; cell *= 0.5, amplitude *= 0.65) {
    const int gw = static_cast<int>(std::ceil(width / cell)) + 2;
    const int gh = static_cast<int>(std::ceil(height / cell)) + 2;
    cv::Mat grid(gh, gw, CV_32FC3);
    for (int y = 0; y < gh; ++y) {
      auto* row = grid.ptr<cv::Vec3f>(y);
      for (int x = 0; x < gw; ++x) {
        const float common = static_cast<float>(rng.uniform(-1.0, 1.0));
        for (int c = 0; c < 3; ++c)
          row[x][c] = static_cast<float>(amplitude * (0.7 * common + 0.3 * rng.uniform(-1, 1)));
      }
    }
    // Crop a random window of the upsampled grid so octaves do not align.
    cv::Mat up;
    cv::resize(grid, up, cv::Size(), cell, cell, cv::INTER_CUBIC);
    const int ox = rng.below(std::max(1, up.cols - width));
    const int oy = rng.below(std::max(1, up.rows - height));
    noise += up(cv::Rect(ox, oy, width, height));
  }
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

// --------------------------------------------------------------------- scene

void SyntheticScene::add_box(const TexturedBox& box, uint64_t seed) {
  if (detail_.empty()) {
    cv::Mat detail;
    cv::cvtColor(
        make_procedural_texture(kDetailSize, kDetailSize, mix_seed(seed, 0xDE7A11ULL), 3.0, 48.0),
        detail, cv::COLOR_BGR2GRAY);
    detail_.push_back(detail);
    while (detail_.back().cols > 4) {
      cv::Mat down;
      cv::resize(detail_.back(), down, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      detail_.push_back(down);
    }
  }
  std::array<Face, 6> faces;
  cv::parallel_for_(cv::Range(0, 6), [&](const cv::Range& range) {
    for (int f = range.start; f < range.end; ++f) {
      const int axis = f / 2;
      Face& face = faces[f];
      face.texel_m = box.texel_m;
      cv::Mat tex;
      if (box.hidden_faces[f]) {
        tex = cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(128));
        face.texel_m = 2.0 * box.half_extents_m.maxCoeff() / 4.0;
      } else {
        const double su = 2.0 * box.half_extents_m[face_axis_u(axis)];
        const double sv = 2.0 * box.half_extents_m[face_axis_v(axis)];
        const int w = std::max(2, static_cast<int>(std::ceil(su / box.texel_m)));
        const int h = std::max(2, static_cast<int>(std::ceil(sv / box.texel_m)));
        // Features from ~1 cm (or 3.5 texels) to a third of the face, at most 40 cm.
        const double min_feature = std::max(3.5, 0.01 / box.texel_m);
        const double max_feature =
            std::max(min_feature, std::min(std::min(w, h) / 3.0, 0.4 / box.texel_m));
        tex = make_procedural_texture(w, h, mix_seed(seed, static_cast<uint64_t>(f)), min_feature,
                                      max_feature);
      }
      face.levels.push_back(tex);
      while (std::min(face.levels.back().cols, face.levels.back().rows) > 4) {
        cv::Mat down;
        cv::pyrDown(face.levels.back(), down);
        face.levels.push_back(down);
      }
    }
  });
  boxes_.push_back(box);
  faces_.push_back(std::move(faces));
}

size_t SyntheticScene::texture_bytes() const {
  size_t bytes = 0;
  for (const auto& faces : faces_)
    for (const Face& face : faces)
      for (const cv::Mat& level : face.levels) bytes += level.total() * level.elemSize();
  return bytes;
}

SyntheticScene SyntheticScene::make_room(uint64_t seed) {
  SyntheticScene scene;
  uint64_t salt = 0;
  // Faces by index 2 * axis + (positive side): what rests on the floor or
  // against a wall is never seen and gets no texture memory.
  constexpr int kBottom = 1 << 4;
  auto add = [&](const Eigen::Vector3d& centre, const Eigen::Vector3d& half, double yaw_deg,
                 double texel_m, int hidden, bool inside = false) {
    scene.add_box(upright_box(centre, half, yaw_deg, texel_m, hidden, inside),
                  mix_seed(seed, ++salt));
  };
  using V = Eigen::Vector3d;
  // The room: x in [-2.5, 2.5], y in [-2.0, 2.8], z in [0, 2.6].
  add(V(0.0, 0.4, 1.3), V(2.5, 2.4, 1.3), 0.0, 0.0125, 0, true);
  // The desk: top (z up to 0.74), two side panels, a back panel.
  add(V(0.0, 1.1, 0.72), V(0.8, 0.4, 0.02), 0.0, 0.003, kBottom);
  add(V(-0.77, 1.1, 0.35), V(0.02, 0.38, 0.35), 0.0, 0.005, kBottom);
  add(V(0.77, 1.1, 0.35), V(0.02, 0.38, 0.35), 0.0, 0.005, kBottom);
  add(V(0.0, 1.46, 0.40), V(0.75, 0.015, 0.28), 0.0, 0.005, 1 << 3);
  // Boxes on the desk (a carton, a tall box, a book, a cube).
  add(V(-0.45, 1.05, 0.83), V(0.14, 0.10, 0.09), 15.0, 0.0025, kBottom);
  add(V(0.05, 1.25, 0.88), V(0.10, 0.08, 0.14), -10.0, 0.0025, kBottom);
  add(V(0.45, 0.98, 0.765), V(0.16, 0.12, 0.025), 30.0, 0.0025, kBottom);
  add(V(0.32, 1.33, 0.81), V(0.07, 0.07, 0.07), 45.0, 0.0025, kBottom);
  // On the floor: boxes and a shelf against the left wall.
  add(V(-1.7, 1.9, 0.35), V(0.35, 0.30, 0.35), 10.0, 0.007, kBottom);
  add(V(1.8, 1.3, 0.25), V(0.30, 0.45, 0.25), -20.0, 0.007, kBottom);
  add(V(1.6, -1.2, 0.40), V(0.30, 0.30, 0.40), 5.0, 0.007, kBottom);
  add(V(-1.9, -0.9, 0.20), V(0.25, 0.40, 0.20), 0.0, 0.007, kBottom);
  add(V(0.9, 2.35, 0.15), V(0.25, 0.2, 0.15), 25.0, 0.007, kBottom);
  add(V(-2.3, 0.6, 0.9), V(0.18, 0.6, 0.9), 0.0, 0.007, kBottom | 1 << 0);
  // Panels on the walls (pictures, a whiteboard): 3 cm steps in depth; the
  // face against the wall is hidden.
  add(V(0.9, 2.785, 1.6), V(0.5, 0.015, 0.35), 0.0, 0.006, 1 << 3);
  add(V(-2.485, -0.7, 1.5), V(0.015, 0.45, 0.3), 0.0, 0.006, 1 << 0);
  add(V(2.485, 0.3, 1.5), V(0.015, 0.5, 0.4), 0.0, 0.006, 1 << 1);
  add(V(0.3, -1.985, 1.4), V(0.6, 0.015, 0.4), 0.0, 0.006, 1 << 2);
  return scene;
}

SyntheticScene SyntheticScene::make_mockup(uint64_t seed) {
  SyntheticScene scene;
  uint64_t salt = 0;
  // A distinct stream from make_room's, so the two worlds differ for one seed.
  const uint64_t world_seed = mix_seed(seed, 0x4D6573736F72ULL);
  // Hidden faces: what rests on the floor or against a wall, and what the
  // camera, never higher than 0.41 m, cannot see (tops above it, the
  // ceiling, the outside of the mockup's boards).
  constexpr int kBottom = 1 << 4, kTop = 1 << 5;
  auto add = [&](const Eigen::Vector3d& centre, const Eigen::Vector3d& half, double yaw_deg,
                 double texel_m, int hidden, bool inside = false) {
    scene.add_box(upright_box(centre, half, yaw_deg, texel_m, hidden, inside),
                  mix_seed(world_seed, ++salt));
  };
  using V = Eigen::Vector3d;
  // Parts of a piece of furniture placed at (x, y) turned by yaw: offsets in
  // the piece's own frame.
  const auto place = [](double x, double y, double yaw_deg, double dx, double dy, double z) {
    const double c = std::cos(yaw_deg * kDeg), s = std::sin(yaw_deg * kDeg);
    return V(x + c * dx - s * dy, y + s * dx + c * dy, z);
  };
  constexpr double kFloor = -0.03;  // the room's floor; the mockup's surface is z = 0
  // The room: x in [-3.2, 3.2], y in [-3.0, 3.0], z in [-0.03, 2.8].
  add(V(0.0, 0.0, 0.5 * (2.8 + kFloor)), V(3.2, 3.0, 0.5 * (2.8 - kFloor)), 0.0, 0.0125, kTop,
      true);
  // The mockup: a 3 cm board with a fine texture (the ground 0.41 m ahead is
  // seen at ~1 mm per pixel), its sides hidden behind the 15 cm edge boards.
  constexpr int kSides = 15;
  add(V(0.0, 0.0, 0.5 * kFloor), V(1.0, 1.0, -0.5 * kFloor), 0.0, 0.003, kBottom | kSides);
  for (int side = 0; side < 2; ++side) {
    const double sign = side ? 1.0 : -1.0;
    add(V(1.01 * sign, 0.0, 0.06), V(0.01, 1.02, 0.09), 0.0, 0.004, kBottom | 1 << side);
    add(V(0.0, 1.01 * sign, 0.06), V(1.0, 0.01, 0.09), 0.0, 0.004, kBottom | 1 << (2 + side));
  }
  // Inside the lap (clear of the robot, which walks 0.7 m from the centre): a
  // block, a cube, a plate; two small boxes in the mockup's corners.
  add(V(0.1, 0.12, 0.08), V(0.16, 0.11, 0.08), 20.0, 0.003, kBottom);
  add(V(-0.22, -0.18, 0.06), V(0.06, 0.06, 0.06), -30.0, 0.003, kBottom);
  add(V(0.18, -0.22, 0.02), V(0.13, 0.10, 0.02), 10.0, 0.003, kBottom);
  add(V(0.92, 0.92, 0.045), V(0.045, 0.045, 0.045), 30.0, 0.003, kBottom);
  add(V(-0.93, -0.91, 0.07), V(0.035, 0.06, 0.07), -10.0, 0.003, kBottom);
  // A desk against the far wall: its top (seen from below) on four legs.
  add(V(0.3, 2.55, 0.72), V(0.8, 0.4, 0.02), 0.0, 0.005, kTop);
  for (double dx : {-0.76, 0.76})
    for (double dy : {-0.36, 0.36})
      add(V(0.3 + dx, 2.55 + dy, 0.5 * (0.70 + kFloor)), V(0.025, 0.025, 0.5 * (0.70 - kFloor)),
          0.0, 0.004, kBottom);
  // Two chairs: seat, four thin legs, backrest.
  const auto chair = [&](double x, double y, double yaw_deg) {
    add(place(x, y, yaw_deg, 0, 0, 0.45), V(0.21, 0.21, 0.02), yaw_deg, 0.004, kTop);
    for (double dx : {-0.18, 0.18})
      for (double dy : {-0.18, 0.18})
        add(place(x, y, yaw_deg, dx, dy, 0.5 * (0.43 + kFloor)),
            V(0.015, 0.015, 0.5 * (0.43 - kFloor)), yaw_deg, 0.003, kBottom);
    add(place(x, y, yaw_deg, 0, 0.2, 0.72), V(0.2, 0.015, 0.25), yaw_deg, 0.004, kTop);
  };
  chair(0.5, 1.85, 0.0);
  chair(-1.6, -1.9, 140.0);
  // A wheeled robot: body on four wheels, a sensor box on top.
  const double robot_x = -1.75, robot_y = 1.5, robot_yaw = 30.0;
  add(place(robot_x, robot_y, robot_yaw, 0, 0, 0.15), V(0.25, 0.19, 0.11), robot_yaw, 0.004,
      kBottom);
  for (double dx : {-0.13, 0.13})
    for (double dy : {-0.22, 0.22})
      add(place(robot_x, robot_y, robot_yaw, dx, dy, kFloor + 0.1), V(0.1, 0.025, 0.1), robot_yaw,
          0.003, kBottom);
  add(place(robot_x, robot_y, robot_yaw, 0.05, 0, 0.32), V(0.1, 0.08, 0.06), robot_yaw, 0.003,
      kBottom);
  // Against the walls (the face at the wall hidden): a cabinet, low
  // cupboards, a rack, a radiator, a chart.
  add(V(-2.95, -0.6, 0.5 * (1.77 + kFloor)), V(0.25, 0.6, 0.5 * (1.77 - kFloor)), 0.0, 0.006,
      kBottom | kTop | 1 << 0);
  add(V(0.4, -2.78, 0.5 * (0.87 + kFloor)), V(1.1, 0.22, 0.5 * (0.87 - kFloor)), 0.0, 0.006,
      kBottom | kTop | 1 << 2);
  add(V(2.88, 0.6, 0.5 * (1.17 + kFloor)), V(0.3, 0.35, 0.5 * (1.17 - kFloor)), 0.0, 0.006,
      kBottom | kTop | 1 << 1);
  add(V(3.17, -1.2, 0.45), V(0.03, 0.5, 0.3), 0.0, 0.005, kTop | 1 << 1);
  add(V(-3.185, 1.4, 0.6), V(0.015, 0.6, 0.4), 0.0, 0.006, kTop | 1 << 0);
  // On the floor: cartons, a toolbox, a bucket-sized box.
  add(V(2.3, -1.9, kFloor + 0.25), V(0.3, 0.25, 0.25), 15.0, 0.006, kBottom);
  add(V(2.2, 2.0, kFloor + 0.2), V(0.25, 0.35, 0.2), -25.0, 0.006, kBottom);
  add(V(-2.2, -2.2, kFloor + 0.3), V(0.35, 0.3, 0.3), 35.0, 0.006, kBottom);
  add(V(-0.5, -1.7, kFloor + 0.12), V(0.25, 0.12, 0.12), 5.0, 0.004, kBottom);
  add(V(1.6, 1.4, kFloor + 0.18), V(0.15, 0.15, 0.18), 0.0, 0.004, kBottom);
  return scene;
}

Result<RenderedImages> SyntheticScene::render(const CameraIntrinsics& camera,
                                              const Pose& T_world_cam,
                                              const RenderOptions& options) const {
  Status valid = camera.validate();
  if (!valid) return Result<RenderedImages>::failure(valid.error());
  if (!(options.min_depth_m >= 0.0 && options.max_depth_m > options.min_depth_m))
    return Result<RenderedImages>::failure("render options: bad depth range");
  const int width = camera.width, height = camera.height;

  // Per-pixel normalised ray (x, y, 1) only with distortion; else analytic.
  std::vector<Eigen::Vector2d> table;
  if (camera.has_distortion()) {
    std::vector<cv::Point2f> pixels;
    pixels.reserve(static_cast<size_t>(width) * height);
    for (int v = 0; v < height; ++v)
      for (int u = 0; u < width; ++u)
        pixels.emplace_back(static_cast<float>(u), static_cast<float>(v));
    const std::vector<cv::Point2f> undistorted = undistort_pixels(camera, pixels);
    table.resize(undistorted.size());
    for (size_t i = 0; i < undistorted.size(); ++i)
      table[i] = {(undistorted[i].x - camera.cx) / camera.fx,
                  (undistorted[i].y - camera.cy) / camera.fy};
  }
  // Normalised ray through a (fractional) pixel position.
  const auto ray = [&](double u, double v) -> Eigen::Vector3d {
    if (table.empty()) return {(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0};
    const double uc = std::clamp(u, 0.0, width - 1.001), vc = std::clamp(v, 0.0, height - 1.001);
    const int u0 = static_cast<int>(uc), v0 = static_cast<int>(vc);
    const double fu = uc - u0, fv = vc - v0;
    const Eigen::Vector2d& a = table[static_cast<size_t>(v0) * width + u0];
    const Eigen::Vector2d& b = table[static_cast<size_t>(v0) * width + u0 + 1];
    const Eigen::Vector2d& c = table[static_cast<size_t>(v0 + 1) * width + u0];
    const Eigen::Vector2d& d = table[static_cast<size_t>(v0 + 1) * width + u0 + 1];
    Eigen::Vector2d p = (1 - fv) * ((1 - fu) * a + fu * b) + fv * ((1 - fu) * c + fu * d);
    // Outside the table (sub-samples beyond the border) extrapolate linearly.
    p.x() += (u - uc) / camera.fx;
    p.y() += (v - vc) / camera.fy;
    return {p.x(), p.y(), 1.0};
  };

  const Eigen::Vector3d light_world(0.3, -0.2, 2.4);
  std::vector<FrameBox> boxes(boxes_.size());
  for (size_t i = 0; i < boxes_.size(); ++i) {
    const TexturedBox& src = boxes_[i];
    const Pose T_box_cam = src.T_world_box.inverse() * T_world_cam;
    FrameBox& b = boxes[i];
    b.M = T_box_cam.linear();
    b.o = T_box_cam.translation();
    b.h = src.half_extents_m;
    b.inside = src.inside;
    b.light = src.T_world_box.inverse() * light_world;
    b.centre_cam = T_world_cam.inverse() * src.T_world_box.translation();
    b.radius = src.half_extents_m.norm() * 1.0001;
    b.projected = !b.inside;
    b.z_min = std::numeric_limits<double>::infinity();
    b.x0 = b.y0 = std::numeric_limits<double>::infinity();
    b.x1 = b.y1 = -std::numeric_limits<double>::infinity();
    const Pose T_cam_box = T_box_cam.inverse();
    for (int corner = 0; corner < 8 && !b.inside; ++corner) {
      const Eigen::Vector3d c_box((corner & 1 ? 1 : -1) * b.h.x(), (corner & 2 ? 1 : -1) * b.h.y(),
                                  (corner & 4 ? 1 : -1) * b.h.z());
      const Eigen::Vector3d c = T_cam_box * c_box;
      b.z_min = std::min(b.z_min, c.z());
      if (c.z() < 1e-3) {
        b.projected = false;
        continue;
      }
      b.x0 = std::min(b.x0, c.x() / c.z()), b.x1 = std::max(b.x1, c.x() / c.z());
      b.y0 = std::min(b.y0, c.y() / c.z()), b.y1 = std::max(b.y1, c.y() / c.z());
    }
    if (b.inside) b.z_min = -std::numeric_limits<double>::infinity();
  }

  bool rooms_enclose = true;
  for (size_t i = 0; i < boxes_.size() && rooms_enclose; ++i) {
    if (!boxes_[i].inside) continue;
    const Pose T_room_world = boxes_[i].T_world_box.inverse();
    for (size_t j = 0; j < boxes_.size() && rooms_enclose; ++j) {
      if (boxes_[j].inside) continue;
      for (int corner = 0; corner < 8; ++corner) {
        const Eigen::Vector3d& h = boxes_[j].half_extents_m;
        const Eigen::Vector3d c_box((corner & 1 ? 1 : -1) * h.x(), (corner & 2 ? 1 : -1) * h.y(),
                                    (corner & 4 ? 1 : -1) * h.z());
        const Eigen::Vector3d c = T_room_world * (boxes_[j].T_world_box * c_box);
        if ((c.cwiseAbs() - boxes_[i].half_extents_m).maxCoeff() > 1e-9) rooms_enclose = false;
      }
    }
  }

  // Tiles with their candidate boxes: a box is a candidate when its bounding
  // sphere touches the tile's frustum (half a pixel of margin for sub-samples).
  constexpr int kTile = 16;
  const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
  const int n_boxes = static_cast<int>(boxes.size());
  std::vector<int> candidates(static_cast<size_t>(tiles_x) * tiles_y * std::max(1, n_boxes));
  std::vector<int> candidate_count(static_cast<size_t>(tiles_x) * tiles_y, 0);
  for (int ty = 0; ty < tiles_y; ++ty) {
    for (int tx = 0; tx < tiles_x; ++tx) {
      const int u0 = tx * kTile, v0 = ty * kTile;
      const int u1 = std::min(width, u0 + kTile) - 1, v1 = std::min(height, v0 + kTile) - 1;
      double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
      for (double u : {u0 - 0.5, u1 + 0.5, 0.5 * (u0 + u1)}) {
        for (double v : {v0 - 0.5, v1 + 0.5, 0.5 * (v0 + v1)}) {
          const Eigen::Vector3d r = ray(u, v);
          xmin = std::min(xmin, r.x()), xmax = std::max(xmax, r.x());
          ymin = std::min(ymin, r.y()), ymax = std::max(ymax, r.y());
        }
      }
      if (!table.empty()) {  // distorted tile edges bulge: widen by a pixel
        xmin -= 1.0 / camera.fx, xmax += 1.0 / camera.fx;
        ymin -= 1.0 / camera.fy, ymax += 1.0 / camera.fy;
      }
      const Eigen::Vector3d planes[4] = {
          Eigen::Vector3d(1, 0, -xmin).normalized(), Eigen::Vector3d(-1, 0, xmax).normalized(),
          Eigen::Vector3d(0, 1, -ymin).normalized(), Eigen::Vector3d(0, -1, ymax).normalized()};
      const size_t tile = static_cast<size_t>(ty) * tiles_x + tx;
      int count = 0;
      for (int i = 0; i < n_boxes; ++i) {
        const FrameBox& b = boxes[i];
        bool visible = true;
        if (b.projected) {
          visible = b.x1 >= xmin && b.x0 <= xmax && b.y1 >= ymin && b.y0 <= ymax;
        } else if (!b.inside) {
          for (const Eigen::Vector3d& n : planes)
            if (n.dot(b.centre_cam) < -b.radius) visible = false;
        }
        if (visible) candidates[tile * n_boxes + count++] = i;
      }
      int* first = &candidates[tile * n_boxes];
      std::sort(first, first + count, [&](int a, int b) {
        if (boxes[a].inside != boxes[b].inside) return boxes[b].inside;
        return boxes[a].z_min < boxes[b].z_min;
      });
      candidate_count[tile] = count;
    }
  }

  std::array<Level, kMaxLevels> detail;
  const int detail_levels = std::min(kMaxLevels, static_cast<int>(detail_.size()));
  for (int l = 0; l < detail_levels; ++l)
    detail[l] = {detail_[l].ptr<uint8_t>(0), detail_[l].step[0], detail_[l].cols, detail_[l].rows};
  std::vector<FaceView> views(faces_.size() * 6);
  for (size_t i = 0; i < faces_.size(); ++i) {
    for (int f = 0; f < 6; ++f) {
      const Face& face = faces_[i][f];
      FaceView& view = views[i * 6 + f];
      view.inv_texel = static_cast<float>(1.0 / face.texel_m);
      view.count = std::min(kMaxLevels, static_cast<int>(face.levels.size()));
      for (int l = 0; l < view.count; ++l) {
        const cv::Mat& m = face.levels[l];
        view.levels[l] = {m.ptr<uint8_t>(0), m.step[0], m.cols, m.rows};
      }
    }
  }

  // Shaded, mip-filtered colour of a hit (BGR, 0-255 floats).
  const float inv_fx = static_cast<float>(1.0 / camera.fx);
  const auto shade = [&](const Hit& hit, float out[3]) {
    const FrameBox& b = boxes[hit.box];
    const FaceView& face = views[hit.box * 6 + hit.face];
    const int axis = hit.face / 2;
    const Eigen::Vector3d p = b.o + hit.t * hit.d_box;
    const int au = face_axis_u(axis), av = face_axis_v(axis);
    const float u = static_cast<float>(p[au] + b.h[au]) * face.inv_texel;
    const float v = static_cast<float>(p[av] + b.h[av]) * face.inv_texel;
    // Mip level from the pixel footprint on the surface (isotropic compromise
    // between the along- and across-view footprints).
    const Eigen::Vector3f d = hit.d_box.cast<float>();
    // lod = log2(t / (fx texel sqrt(cos_theta))), cos_theta = |d_axis| / |d|,
    // in logarithms to spare a square root and two divisions per pixel.
    const float t_scaled = static_cast<float>(hit.t) * inv_fx * face.inv_texel;
    const float d2 = d.squaredNorm();
    const float lod_raw = fast_log2(t_scaled) + 0.25f * fast_log2(d2) -
                          0.25f * fast_log2(std::max(d[axis] * d[axis], 0.0004f * d2));
    const int last = face.count - 1;
    const float lod = std::clamp(lod_raw, 0.0f, static_cast<float>(last));
    const int l0 = static_cast<int>(lod);
    const float blend = lod - static_cast<float>(l0);
    float c0[3];
    const float s0 = 1.0f / static_cast<float>(1 << l0);
    bilinear(face.levels[l0], u * s0, v * s0, c0);
    if (blend > 1.0f / 32.0f && l0 < last) {
      float c1[3];
      bilinear(face.levels[l0 + 1], u * s0 * 0.5f, v * s0 * 0.5f, c1);
      for (int c = 0; c < 3; ++c) c0[c] += blend * (c1[c] - c0[c]);
    }
    // Magnified (lod < 0): modulate with the fine detail, at full strength
    // from 2x magnification on. Each face shifts the tiling differently.
    float detail_gain = 1.0f;
    if (lod_raw < 0.0f && detail_levels > 0) {
      const float strength = kDetailGain * std::min(1.0f, -lod_raw);
      const int level = std::clamp(static_cast<int>(lod_raw + 2.0f), 0, detail_levels - 1);
      const float scale = kDetailScale / static_cast<float>(1 << level);
      const float shift = static_cast<float>((hit.box * 6 + hit.face) * 97);
      const float g =
          bilinear_wrapped(detail[level], (u + shift) * scale, (v + 0.37f * shift) * scale);
      detail_gain = 1.0f + strength * (g / 128.0f - 1.0f);
    }
    // Lambertian point light plus ambient; the normal points to the viewer's side.
    float n_sign = (hit.face % 2 == 1) ? 1.0f : -1.0f;
    if (b.inside) n_sign = -n_sign;
    const Eigen::Vector3f to_light = (b.light - p).cast<float>();
    const float dist2 = to_light.squaredNorm();
    const float cos_light = std::max(0.0f, n_sign * to_light[axis] / std::sqrt(dist2));
    const float gain = detail_gain * (kAmbient + kDiffuse * cos_light / (1.0f + kFalloff * dist2));
    for (int c = 0; c < 3; ++c) out[c] = c0[c] * gain;
  };

  RenderedImages images;
  images.color.create(height, width, CV_8UC3);
  images.depth.create(height, width, CV_16UC1);
  cv::Mat ids(height, width, CV_16SC1);
  const double units = camera.depth_units_per_metre;
  const auto tile_of = [&](int u, int v) {
    return static_cast<size_t>(v / kTile) * tiles_x + static_cast<size_t>(u / kTile);
  };
  const auto store = [](uint8_t* px, const float c[3]) {
    for (int k = 0; k < 3; ++k) px[k] = static_cast<uint8_t>(std::clamp(c[k], 0.0f, 255.0f) + 0.5f);
  };

  // Pass 1: one ray per pixel centre for depth, surface id and colour.
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      uint8_t* crow = images.color.ptr<uint8_t>(v);
      uint16_t* drow = images.depth.ptr<uint16_t>(v);
      int16_t* irow = ids.ptr<int16_t>(v);
      for (int u = 0; u < width; ++u) {
        const size_t tile = tile_of(u, v);
        const Hit hit = cast_ray(boxes, &candidates[tile * n_boxes], candidate_count[tile],
                                 ray(u, v), rooms_enclose);
        float c[3] = {kBackground, kBackground, kBackground};
        uint16_t raw = 0;
        if (hit.box >= 0) {
          shade(hit, c);
          if (hit.t >= options.min_depth_m && hit.t <= options.max_depth_m)
            raw = static_cast<uint16_t>(std::min(65535.0, std::round(hit.t * units)));
          irow[u] = static_cast<int16_t>(hit.box * 6 + hit.face);
        } else {
          irow[u] = -1;
        }
        drow[u] = raw;
        store(crow + 3 * u, c);
      }
    }
  });

  // Pass 2: pixels on a surface boundary get n x n colour rays (anti-aliased
  // silhouettes and creases); depth stays the exact centre value.
  const int n_sub = std::max(1, options.edge_subsamples);
  if (n_sub > 1) {
    cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
      for (int v = rows.start; v < rows.end; ++v) {
        const int16_t* irow = ids.ptr<int16_t>(v);
        uint8_t* crow = images.color.ptr<uint8_t>(v);
        for (int u = 0; u < width; ++u) {
          const int16_t id = irow[u];
          const bool edge = (u > 0 && irow[u - 1] != id) || (u + 1 < width && irow[u + 1] != id) ||
                            (v > 0 && ids.at<int16_t>(v - 1, u) != id) ||
                            (v + 1 < height && ids.at<int16_t>(v + 1, u) != id);
          if (!edge) continue;
          const size_t tile = tile_of(u, v);
          float sum[3] = {0, 0, 0};
          for (int j = 0; j < n_sub; ++j) {
            for (int i = 0; i < n_sub; ++i) {
              const double su = u + (i + 0.5) / n_sub - 0.5, sv = v + (j + 0.5) / n_sub - 0.5;
              const Hit hit = cast_ray(boxes, &candidates[tile * n_boxes], candidate_count[tile],
                                       ray(su, sv), rooms_enclose);
              float c[3] = {kBackground, kBackground, kBackground};
              if (hit.box >= 0) shade(hit, c);
              for (int k = 0; k < 3; ++k) sum[k] += c[k];
            }
          }
          for (float& s : sum) s /= static_cast<float>(n_sub * n_sub);
          store(crow + 3 * u, sum);
        }
      }
    });
  }
  return images;
}

// ------------------------------------------------------------------- timing

int64_t synthetic_stamp_ns(size_t index) {
  // Whole microseconds: frame i at round(i * 1e6 / 30) us.
  const int64_t us = (static_cast<int64_t>(index) * 1'000'000 + 15) / 30;
  return kSyntheticStartStampNs + us * 1000;
}

double synthetic_time_s(size_t index) {
  return static_cast<double>(synthetic_stamp_ns(index) - kSyntheticStartStampNs) * 1e-9;
}

// -------------------------------------------------------------- camera paths

namespace {

// Camera-in-world attitude looking along forward with the world z axis up.
Eigen::Matrix3d look_along(const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x, R.col(1) = y, R.col(2) = z;
  return R;
}

// The sweep shape: 0 -> +1 -> -1 -> 0 over s in [0, 1], zero slope at both
// ends; three harmonics chosen to minimise the peak slope (6.245).
double sweep_shape(double s) {
  constexpr double b1 = 0.8262, b2 = -0.2479, b3 = -(b1 + 2.0 * b2) / 3.0;
  constexpr double kPeak = 0.99995587;  // max of the sum, so the shape peaks at exactly 1
  return (b1 * std::sin(2 * kPi * s) + b2 * std::sin(4 * kPi * s) + b3 * std::sin(6 * kPi * s)) /
         kPeak;
}

// A point of the walking lap at arc length s (any s: laps repeat): position
// on the ground plane and heading (rad, about world z, 0 = along +x).
struct LapPoint {
  Eigen::Vector2d xy;
  double heading = 0.0;
};
LapPoint lap_point(double s) {
  constexpr double r = kWalkCornerRadiusM;
  constexpr double straight = kWalkLapSideM - 2.0 * r;
  const double quarter = straight + 0.5 * kPi * r;
  const double lap = 4.0 * quarter;
  double u = std::fmod(s, lap);
  if (u < 0.0) u += lap;
  const int j = std::min(3, static_cast<int>(u / quarter));
  u -= j * quarter;
  // Quarter 0: the side y = -side/2 walked along +x, then the arc turning
  // left into the side x = +side/2; quarter j is quarter 0 turned j * 90 deg.
  Eigen::Vector2d p;
  double heading;
  if (u < straight) {
    p = Eigen::Vector2d(-0.5 * straight + u, -0.5 * kWalkLapSideM);
    heading = 0.0;
  } else {
    const double theta = -0.5 * kPi + (u - straight) / r;
    p = Eigen::Vector2d(0.5 * straight + r * std::cos(theta),
                        -0.5 * straight + r * std::sin(theta));
    heading = theta + 0.5 * kPi;
  }
  const Eigen::Rotation2Dd turn(0.5 * kPi * j);
  return {turn * p, heading + 0.5 * kPi * j};
}

// The camera on its mast, tilted down, in the trunk frame (x forward, y
// left, z up; origin at the trunk's centre).
Pose camera_on_mast() {
  Pose T_trunk_cam = Pose::Identity();
  T_trunk_cam.linear() = look_along(
      Eigen::Vector3d(std::cos(kWalkTiltDeg * kDeg), 0.0, -std::sin(kWalkTiltDeg * kDeg)));
  T_trunk_cam.translation() = Eigen::Vector3d(0.0, 0.0, kWalkMastM);
  return T_trunk_cam;
}

}  // namespace

double walking_lap_length_m() {
  return 4.0 * (kWalkLapSideM - 2.0 * kWalkCornerRadiusM) + 2.0 * kPi * kWalkCornerRadiusM;
}

std::optional<HexapodGait> walking_gait(const std::string& scene) {
  HexapodGait g;
  if (scene == "messor_tripod95" || scene == "messor_tripod45") {
    const bool fast = scene == "messor_tripod95";
    g.name = "tripod";
    g.speed_mps = (fast ? 0.95 : 0.45) * 0.16;
    g.step_m = 0.10;
    g.swing_fraction = 0.75;
    g.pitch_period_steps = 1;
    g.roll_period_steps = 2;
    g.bounce_m = 0.005;
    g.pitch_deg = 1.0;
    g.roll_deg = 1.5;
    g.yaw_deg = 0.8;
    g.surge = 0.15;
    g.vibration_deg = fast ? 1.3 : 0.6;
    g.vibration_hz = 7.0;
    return g;
  }
  if (scene == "messor_crawl") {
    g.name = "crawl";
    g.speed_mps = 0.05;
    g.step_m = 0.02;
    g.swing_fraction = 0.5;
    g.pitch_period_steps = 3;
    g.roll_period_steps = 6;
    g.bounce_m = 0.0015;
    g.pitch_deg = 0.4;
    g.roll_deg = 0.6;
    g.yaw_deg = 0.0;
    g.surge = 0.05;
    g.vibration_deg = 0.12;
    g.vibration_hz = 7.0;
    return g;
  }
  return std::nullopt;
}

Result<CameraPath> CameraPath::make(const std::string& scene, uint64_t seed) {
  CameraPath path;
  path.scene_ = scene;
  Rng rng(mix_seed(seed, 0x7061746855ULL));
  const auto wave = [&](double amplitude, double hz, double jitter) {
    return Wave{amplitude, 2.0 * kPi * hz * rng.uniform(1.0 - jitter, 1.0 + jitter),
                rng.uniform(0.0, 2.0 * kPi)};
  };
  if (scene == "desk") {
    const Eigen::Vector3d position(0.0, 0.0, 1.35), target(0.0, 1.1, 0.78);
    path.base_.linear() = look_along(target - position);
    path.base_.translation() = position;
    path.position_waves_[0] = {wave(0.10, 0.13, 0.1), wave(0.03, 0.37, 0.1)};
    path.position_waves_[1] = {wave(0.06, 0.11, 0.1), wave(0.02, 0.29, 0.1)};
    path.position_waves_[2] = {wave(0.04, 0.17, 0.1), wave(0.015, 0.41, 0.1)};
    for (auto& axis : path.rotation_waves_)
      axis = {wave(2.5 * kDeg, 0.19, 0.1), wave(1.0 * kDeg, 0.53, 0.1)};
    return path;
  }
  if (scene == "rotation") {
    path.base_.linear() =
        look_along(Eigen::Vector3d(0.0, std::cos(10 * kDeg), -std::sin(10 * kDeg)));
    path.base_.translation() = Eigen::Vector3d(0.0, 0.0, 1.3);
    for (auto& axis : path.position_waves_) axis = {wave(0.02, 0.3, 1.0 / 3.0)};
    for (auto& axis : path.rotation_waves_) axis = {wave(0.2 * kDeg, 1.3, 0.2 / 1.3)};
    for (int k = 0; k < 12; ++k) path.sweep_signs_.push_back(rng.uniform() < 0.5 ? -1.0 : 1.0);
    return path;
  }
  if (std::optional<HexapodGait> gait = walking_gait(scene)) {
    path.walking_ = true;
    path.gait_ = *gait;
    // Whole gait cycles per lap (the step shortened or stretched a little),
    // so that laps repeat.
    const int cycle = std::lcm(gait->pitch_period_steps, gait->roll_period_steps);
    const double lap = walking_lap_length_m();
    const long cycles = std::max(1L, std::lround(lap / (gait->step_m * cycle)));
    path.gait_.step_m = lap / static_cast<double>(cycles * cycle);
    path.step_hz_ = gait->speed_mps / path.gait_.step_m;
    const double straight = kWalkLapSideM - 2.0 * kWalkCornerRadiusM;
    const double quarter = straight + 0.5 * kPi * kWalkCornerRadiusM;
    path.start_s_m_ = rng.below(4) * quarter + 0.5 * straight;
    path.start_steps_ = rng.uniform();
    path.shake_seed_ = rng.next_u64();
    const LapPoint start = lap_point(path.start_s_m_);
    Pose T_world_trunk = Pose::Identity();
    T_world_trunk.linear() =
        Eigen::AngleAxisd(start.heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T_world_trunk.translation() =
        Eigen::Vector3d(start.xy.x(), start.xy.y(), kWalkCameraHeightM - kWalkMastM);
    path.base_ = T_world_trunk * camera_on_mast();
    return path;
  }
  return Result<CameraPath>::failure(
      "unknown synthetic scene '" + scene +
      "' (known: desk, rotation, messor_tripod95, messor_tripod45, messor_crawl)");
}

double CameraPath::lap_period_s() const {
  return walking_ ? walking_lap_length_m() / gait_.speed_mps : 0.0;
}

GaitPhase CameraPath::gait_at(double t_s) const {
  GaitPhase phase;
  if (!walking_) return phase;
  const double steps = start_steps_ + step_hz_ * t_s;
  const double k = std::floor(steps);
  phase.step = static_cast<long>(k);
  phase.phase = steps - k;
  phase.swing = phase.phase < gait_.swing_fraction;
  if (phase.swing) {
    const double e = std::sin(kPi * phase.phase / gait_.swing_fraction);
    phase.envelope = e * e;
  }
  return phase;
}

Pose CameraPath::walking_pose_at(double t_s) const {
  const HexapodGait& g = gait_;
  const double steps = start_steps_ + step_hz_ * t_s;
  // Zero in the middle of the swing of step 0: the trunk sags lowest there
  // (three legs, or five, carry it) and is highest in the support phase.
  const double from_mid_swing = steps - 0.5 * g.swing_fraction;
  const double start_from_mid_swing = start_steps_ - 0.5 * g.swing_fraction;
  // Speed v (1 + surge cos(2 pi from_mid_swing)), fastest mid-swing.
  const double surge_m = g.surge * g.speed_mps / (2.0 * kPi * step_hz_);
  const double s =
      start_s_m_ + g.speed_mps * t_s +
      surge_m * (std::sin(2.0 * kPi * from_mid_swing) - std::sin(2.0 * kPi * start_from_mid_swing));
  const LapPoint lap = lap_point(s);
  const double bounce = -g.bounce_m * std::cos(2.0 * kPi * from_mid_swing);
  double pitch = g.pitch_deg * kDeg * std::sin(2.0 * kPi * from_mid_swing / g.pitch_period_steps);
  double roll = g.roll_deg * kDeg * std::cos(2.0 * kPi * from_mid_swing / g.roll_period_steps);
  double yaw = g.yaw_deg * kDeg * std::sin(2.0 * kPi * from_mid_swing / g.roll_period_steps);
  const GaitPhase phase = gait_at(t_s);
  if (phase.envelope > 0.0 && g.vibration_deg > 0.0) {
    // The shake of this step: its own strength and phases, from the seed.
    Rng rng(mix_seed(shake_seed_, static_cast<uint64_t>(phase.step)));
    const double amplitude = g.vibration_deg * kDeg * rng.uniform(0.7, 1.3) * phase.envelope;
    const double arg = 2.0 * kPi * g.vibration_hz * phase.phase / step_hz_;
    pitch += amplitude * std::sin(arg + rng.uniform(0.0, 2.0 * kPi));
    roll += amplitude * std::sin(arg + rng.uniform(0.0, 2.0 * kPi));
    yaw += 0.7 * amplitude * std::sin(arg + rng.uniform(0.0, 2.0 * kPi));
  }
  Pose T_world_trunk = Pose::Identity();
  T_world_trunk.linear() = (Eigen::AngleAxisd(lap.heading + yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                               .toRotationMatrix();
  T_world_trunk.translation() =
      Eigen::Vector3d(lap.xy.x(), lap.xy.y(), kWalkCameraHeightM - kWalkMastM + bounce);
  static const Pose kTrunkCam = camera_on_mast();
  return T_world_trunk * kTrunkCam;
}

Pose CameraPath::pose_at(double t_s) const {
  if (walking_) return walking_pose_at(t_s);
  const auto eval = [t_s](const std::vector<Wave>& waves) {
    double sum = 0.0;
    for (const Wave& w : waves) sum += w.amplitude * std::sin(w.omega * t_s + w.phase);
    return sum;
  };
  Eigen::Vector3d offset, rotation_vector;
  for (int i = 0; i < 3; ++i) {
    offset[i] = eval(position_waves_[i]);
    rotation_vector[i] = eval(rotation_waves_[i]);
  }
  Eigen::Matrix3d R_base_cam = Eigen::Matrix3d::Identity();
  if (scene_ == "rotation" && !sweep_signs_.empty()) {
    const double segment = std::floor(t_s / kRotationSweepS);
    const double s = t_s / kRotationSweepS - segment;
    const long k = static_cast<long>(segment);
    const long n_signs = static_cast<long>(sweep_signs_.size());
    const double sign = sweep_signs_[static_cast<size_t>(((k % n_signs) + n_signs) % n_signs)];
    // Camera axes in the order yaw (y), pitch (x), roll (z).
    static const int kAxes[3] = {1, 0, 2};
    const int axis = kAxes[((k % 3) + 3) % 3];
    const double angle = sign * kRotationAmplitudeDeg * kDeg * sweep_shape(s);
    R_base_cam = Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
  }
  const double tremor = rotation_vector.norm();
  if (tremor > 0.0)
    R_base_cam =
        R_base_cam * Eigen::AngleAxisd(tremor, rotation_vector / tremor).toRotationMatrix();
  Pose pose = Pose::Identity();
  pose.linear() = base_.linear() * R_base_cam;
  pose.translation() = base_.translation() + offset;
  return pose;
}

// ------------------------------------------------------------ sensor effects

void add_depth_noise(cv::Mat& depth, double depth_units_per_metre, double sigma_at_1m,
                     uint64_t seed) {
  if (sigma_at_1m <= 0.0 || depth.empty() || depth.type() != CV_16UC1) return;
  cv::parallel_for_(cv::Range(0, depth.rows), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      // One stream per row: the result does not depend on the thread split.
      Rng rng(mix_seed(seed, static_cast<uint64_t>(v)));
      uint16_t* row = depth.ptr<uint16_t>(v);
      for (int u = 0; u < depth.cols; ++u) {
        const double n = rng.normal();
        if (row[u] == 0) continue;
        const double z = row[u] / depth_units_per_metre;
        const double noisy = (z + sigma_at_1m * z * z * n) * depth_units_per_metre;
        row[u] = static_cast<uint16_t>(std::clamp(std::round(noisy), 1.0, 65535.0));
      }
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
  for (int gy = 0; gy < 12; ++gy) {
    for (int gx = 0; gx < 16; ++gx) {
      const int u = (2 * gx + 1) * depth.cols / 32, v = (2 * gy + 1) * depth.rows / 24;
      const uint16_t raw = depth.at<uint16_t>(v, u);
      if (raw == 0) continue;
      const Eigen::Vector3d p_prev =
          T_prev_cur * camera.backproject(u, v, raw / depth_units_per_metre);
      if (p_prev.z() <= 0.05) continue;
      flows.push_back(Eigen::Vector2d(u, v) - camera.project(p_prev));
    }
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

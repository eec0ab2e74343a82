#pragma once
// Internal to the simulator (rgbd_sim): how the renderer reads the face
// textures and their mip levels.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace rgbd::sim {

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

constexpr int kDetailSize = 512;  // texels, a power of two (wrapped with a mask)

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

}  // namespace rgbd::sim

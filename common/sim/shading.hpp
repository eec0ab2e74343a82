#pragma once
// Internal to the simulator (rgbd_sim): the colour of a ray's hit: the face
// texture, mip-filtered by the pixel's footprint, fine detail where the
// texture is magnified, and a point light over ambient.

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "common/sim/ray_cast.hpp"
#include "common/sim/texture_sampling.hpp"

namespace rgbd::sim {

constexpr float kAmbient = 0.75f;
constexpr float kDiffuse = 0.3f;
constexpr float kFalloff = 0.04f;     // 1 / (1 + k d^2) attenuation of the point light
constexpr float kDetailScale = 4.0f;  // detail texels per face texel
constexpr float kDetailGain = 0.45f;  // contrast of the detail at full strength

// The scene's textures as raw memory for one frame (SyntheticScene::texture_views).
struct SceneTextureViews {
  std::vector<FaceView> faces;  // index box * 6 + face
  std::array<Level, kMaxLevels> detail;
  int detail_levels = 0;
};

// Shades hits on the boxes of one frame. Holds references: boxes and
// textures must outlive it.
class SurfaceShader {
 public:
  SurfaceShader(const std::vector<FrameBox>& boxes, const SceneTextureViews& textures, double fx)
      : boxes_(boxes), textures_(textures), inv_fx_(static_cast<float>(1.0 / fx)) {}

  // Shaded, mip-filtered colour of a hit (BGR, 0-255 floats).
  void shade(const Hit& hit, float out[3]) const;

 private:
  // Mip level (unclamped; < 0 where magnified) from the pixel footprint on
  // the surface: an isotropic compromise between the along- and across-view
  // footprints.
  float mip_lod(const Hit& hit, const FaceView& face, int axis) const;
  // Trilinear texture colour at texel (u, v) of level 0.
  static void sample_mipmapped(const FaceView& face, float u, float v, float lod_raw, float out[3]);
  // Magnified (lod < 0): the fine detail's modulation, at full strength from
  // 2x magnification on; 1 otherwise. Each face shifts the tiling differently.
  float detail_gain(int face_id, float u, float v, float lod_raw) const;
  // Lambertian point light plus ambient at p (box frame) on a face; the
  // normal points to the viewer's side.
  static float light_gain(const FrameBox& b, int face, const Eigen::Vector3d& p);

  const std::vector<FrameBox>& boxes_;
  const SceneTextureViews& textures_;
  const float inv_fx_;
};

inline float SurfaceShader::mip_lod(const Hit& hit, const FaceView& face, int axis) const {
  const Eigen::Vector3f d = hit.d_box.cast<float>();
  // lod = log2(t / (fx texel sqrt(cos_theta))), cos_theta = |d_axis| / |d|,
  // in logarithms to spare a square root and two divisions per pixel.
  const float t_scaled = static_cast<float>(hit.t) * inv_fx_ * face.inv_texel;
  const float d2 = d.squaredNorm();
  return fast_log2(t_scaled) + 0.25f * fast_log2(d2) -
         0.25f * fast_log2(std::max(d[axis] * d[axis], 0.0004f * d2));
}

inline void SurfaceShader::sample_mipmapped(const FaceView& face, float u, float v, float lod_raw,
                                            float out[3]) {
  const int last = face.count - 1;
  const float lod = std::clamp(lod_raw, 0.0f, static_cast<float>(last));
  const int l0 = static_cast<int>(lod);
  const float blend = lod - static_cast<float>(l0);
  const float s0 = 1.0f / static_cast<float>(1 << l0);
  bilinear(face.levels[l0], u * s0, v * s0, out);
  if (!(blend > 1.0f / 32.0f && l0 < last)) return;
  float c1[3];
  bilinear(face.levels[l0 + 1], u * s0 * 0.5f, v * s0 * 0.5f, c1);
  for (int c = 0; c < 3; ++c) out[c] += blend * (c1[c] - out[c]);
}

inline float SurfaceShader::detail_gain(int face_id, float u, float v, float lod_raw) const {
  const int levels = textures_.detail_levels;
  if (!(lod_raw < 0.0f && levels > 0)) return 1.0f;
  const float strength = kDetailGain * std::min(1.0f, -lod_raw);
  const int level = std::clamp(static_cast<int>(lod_raw + 2.0f), 0, levels - 1);
  const float scale = kDetailScale / static_cast<float>(1 << level);
  const float shift = static_cast<float>(face_id * 97);
  const float g =
      bilinear_wrapped(textures_.detail[level], (u + shift) * scale, (v + 0.37f * shift) * scale);
  return 1.0f + strength * (g / 128.0f - 1.0f);
}

inline float SurfaceShader::light_gain(const FrameBox& b, int face, const Eigen::Vector3d& p) {
  const int axis = face / 2;
  float n_sign = (face % 2 == 1) ? 1.0f : -1.0f;
  if (b.inside) n_sign = -n_sign;
  const Eigen::Vector3f to_light = (b.light - p).cast<float>();
  const float dist2 = to_light.squaredNorm();
  const float cos_light = std::max(0.0f, n_sign * to_light[axis] / std::sqrt(dist2));
  return kAmbient + kDiffuse * cos_light / (1.0f + kFalloff * dist2);
}

inline void SurfaceShader::shade(const Hit& hit, float out[3]) const {
  const FrameBox& b = boxes_[hit.box];
  const int face_id = hit.box * 6 + hit.face;
  const FaceView& face = textures_.faces[face_id];
  const int axis = hit.face / 2;
  const Eigen::Vector3d p = b.o + hit.t * hit.d_box;
  const int au = face_axis_u(axis), av = face_axis_v(axis);
  const float u = static_cast<float>(p[au] + b.h[au]) * face.inv_texel;
  const float v = static_cast<float>(p[av] + b.h[av]) * face.inv_texel;
  const float lod_raw = mip_lod(hit, face, axis);
  float c0[3];
  sample_mipmapped(face, u, v, lod_raw, c0);
  const float gain = detail_gain(face_id, u, v, lod_raw) * light_gain(b, hit.face, p);
  for (int c = 0; c < 3; ++c) out[c] = c0[c] * gain;
}

}  // namespace rgbd::sim

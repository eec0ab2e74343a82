// The ray-casting renderer of the synthetic scenes: per frame, the culling
// (culling.hpp), then one ray per pixel for depth, surface id and colour,
// then sub-sampled colour on the pixels at surface edges; the colour of a
// hit comes from the shader (shading.hpp).
#include <algorithm>
#include <cmath>
#include <vector>

#include "common/sim/culling.hpp"
#include "common/sim/ray_cast.hpp"
#include "common/sim/shading.hpp"
#include "common/sim/synthetic_scene.hpp"
#include "common/sim/texture_sampling.hpp"

namespace rgbd::sim {

namespace {

constexpr float kBackground = 40.0f;  // grey of a ray that hits nothing

// What a ray cast needs for one frame: the boxes, their culling per tile,
// the pixel rays and the shader.
struct FrameCaster {
  const std::vector<FrameBox>& boxes;
  const TileCandidates& tiles;
  const PixelRays& rays;
  bool rooms_enclose = true;
  const SurfaceShader& shader;

  // The hit of the ray through pixel position (u, v) of tile.
  Hit cast(size_t tile, double u, double v) const {
    return cast_ray(boxes, tiles.candidates(tile), tiles.count(tile), rays.at(u, v), rooms_enclose);
  }
  // The colour of a hit; the background where it hits nothing.
  void colour(const Hit& hit, float out[3]) const {
    out[0] = out[1] = out[2] = kBackground;
    if (hit.box >= 0) shader.shade(hit, out);
  }
};

void store_colour(uint8_t* px, const float c[3]) {
  for (int k = 0; k < 3; ++k) px[k] = static_cast<uint8_t>(std::clamp(c[k], 0.0f, 255.0f) + 0.5f);
}

// Depth of a hit in the camera's units, 0 outside the depth range.
uint16_t depth_of(const Hit& hit, const RenderOptions& options, double units) {
  if (hit.box >= 0 && hit.t >= options.min_depth_m && hit.t <= options.max_depth_m)
    return static_cast<uint16_t>(std::min(65535.0, std::round(hit.t * units)));
  return 0;
}

// Pass 1 on row v: one ray per pixel centre for depth, surface id (box * 6
// + face, -1 for none) and colour.
void cast_pixel_centres(const FrameCaster& caster, const RenderOptions& options, double units,
                        int v, RenderedImages& images, cv::Mat& ids) {
  uint8_t* crow = images.color.ptr<uint8_t>(v);
  uint16_t* drow = images.depth.ptr<uint16_t>(v);
  int16_t* irow = ids.ptr<int16_t>(v);
  for (int u = 0; u < images.color.cols; ++u) {
    const Hit hit = caster.cast(caster.tiles.tile_of(u, v), u, v);
    float c[3];
    caster.colour(hit, c);
    irow[u] = static_cast<int16_t>(hit.box >= 0 ? hit.box * 6 + hit.face : -1);
    drow[u] = depth_of(hit, options, units);
    store_colour(crow + 3 * u, c);
  }
}

// A pixel whose surface id differs from one of its four neighbours'.
bool on_surface_edge(const cv::Mat& ids, int u, int v) {
  const int16_t* irow = ids.ptr<int16_t>(v);
  const int16_t id = irow[u];
  return (u > 0 && irow[u - 1] != id) || (u + 1 < ids.cols && irow[u + 1] != id) ||
         (v > 0 && ids.at<int16_t>(v - 1, u) != id) ||
         (v + 1 < ids.rows && ids.at<int16_t>(v + 1, u) != id);
}

// Mean colour of n x n rays spread evenly over pixel (u, v).
void supersampled_colour(const FrameCaster& caster, int u, int v, int n_sub, float mean[3]) {
  const size_t tile = caster.tiles.tile_of(u, v);
  float sum[3] = {0, 0, 0};
  for (int s = 0; s < n_sub * n_sub; ++s) {  // row j = s / n_sub, column i = s % n_sub
    const int i = s % n_sub, j = s / n_sub;
    const double su = u + (i + 0.5) / n_sub - 0.5, sv = v + (j + 0.5) / n_sub - 0.5;
    float c[3];
    caster.colour(caster.cast(tile, su, sv), c);
    for (int k = 0; k < 3; ++k) sum[k] += c[k];
  }
  for (int k = 0; k < 3; ++k) mean[k] = sum[k] / static_cast<float>(n_sub * n_sub);
}

// Pass 2 on row v: pixels on a surface boundary get n x n colour rays
// (anti-aliased silhouettes and creases); depth stays the exact centre value.
void antialias_edges(const FrameCaster& caster, const cv::Mat& ids, int n_sub, int v,
                     cv::Mat& color) {
  uint8_t* crow = color.ptr<uint8_t>(v);
  for (int u = 0; u < color.cols; ++u) {
    if (!on_surface_edge(ids, u, v)) continue;
    float mean[3];
    supersampled_colour(caster, u, v, n_sub, mean);
    store_colour(crow + 3 * u, mean);
  }
}

}  // namespace

}  // namespace rgbd::sim

namespace rgbd {

sim::SceneTextureViews SyntheticScene::texture_views() const {
  sim::SceneTextureViews views;
  const auto level_of = [](const cv::Mat& m) {
    return sim::Level{m.ptr<uint8_t>(0), m.step[0], m.cols, m.rows};
  };
  views.detail_levels = std::min(sim::kMaxLevels, static_cast<int>(detail_.size()));
  for (int l = 0; l < views.detail_levels; ++l) views.detail[l] = level_of(detail_[l]);
  views.faces.resize(faces_.size() * 6);
  for (size_t i = 0; i < faces_.size(); ++i) {
    for (int f = 0; f < 6; ++f) {
      const Face& face = faces_[i][f];
      sim::FaceView& view = views.faces[i * 6 + f];
      view.inv_texel = static_cast<float>(1.0 / face.texel_m);
      view.count = std::min(sim::kMaxLevels, static_cast<int>(face.levels.size()));
      for (int l = 0; l < view.count; ++l) view.levels[l] = level_of(face.levels[l]);
    }
  }
  return views;
}

Result<RenderedImages> SyntheticScene::render(const CameraIntrinsics& camera,
                                              const Pose& T_world_cam,
                                              const RenderOptions& options) const {
  Status valid = camera.validate();
  if (!valid) return Result<RenderedImages>::failure(valid.error());
  if (!(options.min_depth_m >= 0.0 && options.max_depth_m > options.min_depth_m))
    return Result<RenderedImages>::failure("render options: bad depth range");

  const sim::PixelRays rays(camera);
  const std::vector<sim::FrameBox> boxes = sim::frame_boxes(boxes_, T_world_cam);
  const sim::TileCandidates tiles = sim::cull_tiles(boxes, rays);
  const sim::SceneTextureViews textures = texture_views();
  const sim::SurfaceShader shader(boxes, textures, camera.fx);
  const sim::FrameCaster caster{boxes, tiles, rays, sim::rooms_enclose_solids(boxes_), shader};

  RenderedImages images;
  images.color.create(camera.height, camera.width, CV_8UC3);
  images.depth.create(camera.height, camera.width, CV_16UC1);
  cv::Mat ids(camera.height, camera.width, CV_16SC1);
  const double units = camera.depth_units_per_metre;
  cv::parallel_for_(cv::Range(0, camera.height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v)
      sim::cast_pixel_centres(caster, options, units, v, images, ids);
  });
  const int n_sub = std::max(1, options.edge_subsamples);
  if (n_sub == 1) return images;
  cv::parallel_for_(cv::Range(0, camera.height), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v)
      sim::antialias_edges(caster, ids, n_sub, v, images.color);
  });
  return images;
}

}  // namespace rgbd

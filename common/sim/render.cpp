// The ray-casting renderer of the synthetic scenes.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "common/sim/ray_cast.hpp"
#include "common/sim/synthetic_scene.hpp"
#include "common/sim/texture_sampling.hpp"

namespace rgbd {

using namespace sim;

namespace {

constexpr float kAmbient = 0.75f;
constexpr float kDiffuse = 0.3f;
constexpr float kFalloff = 0.04f;  // 1 / (1 + k d^2) attenuation of the point light
constexpr float kBackground = 40.0f;
constexpr float kDetailScale = 4.0f;  // detail texels per face texel
constexpr float kDetailGain = 0.45f;  // contrast of the detail at full strength

}  // namespace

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

}  // namespace rgbd

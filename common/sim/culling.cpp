// Per-frame set-up of the renderer: pixel rays, boxes in the camera frame,
// and the culling of boxes per image tile.
#include "common/sim/culling.hpp"

#include <algorithm>
#include <array>
#include <limits>

namespace rgbd::sim {

namespace {

// Corner of a box of half extents h; bit i of corner picks the positive side
// of axis i.
Eigen::Vector3d box_corner(const Eigen::Vector3d& h, int corner) {
  return Eigen::Vector3d((corner & 1 ? 1 : -1) * h.x(), (corner & 2 ? 1 : -1) * h.y(),
                         (corner & 4 ? 1 : -1) * h.z());
}

// Grows the projected bounds of a box by a point of the normalised image plane.
void extend_bounds(FrameBox& b, double x, double y) {
  b.x0 = std::min(b.x0, x), b.x1 = std::max(b.x1, x);
  b.y0 = std::min(b.y0, y), b.y1 = std::max(b.y1, y);
}

// The bounds of a solid box's corners on the normalised image plane and
// their nearest z-depth; projected stays true only while every corner lies
// in front of the camera.
void bound_corners(const Pose& T_cam_box, FrameBox& b) {
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d c = T_cam_box * box_corner(b.h, corner);
    b.z_min = std::min(b.z_min, c.z());
    if (c.z() < 1e-3)
      b.projected = false;
    else
      extend_bounds(b, c.x() / c.z(), c.y() / c.z());
  }
}

FrameBox frame_box(const TexturedBox& src, const Pose& T_world_cam,
                   const Eigen::Vector3d& light_world) {
  const Pose T_box_cam = src.T_world_box.inverse() * T_world_cam;
  FrameBox b;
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
  if (b.inside) {
    b.z_min = -std::numeric_limits<double>::infinity();
    return b;
  }
  bound_corners(T_box_cam.inverse(), b);
  return b;
}

bool box_inside_room(const TexturedBox& room, const TexturedBox& box) {
  const Pose T_room_world = room.T_world_box.inverse();
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d c =
        T_room_world * (box.T_world_box * box_corner(box.half_extents_m, corner));
    if ((c.cwiseAbs() - room.half_extents_m).maxCoeff() > 1e-9) return false;
  }
  return true;
}

// A tile's frustum: the bounds of its rays on the normalised image plane.
struct TileBounds {
  double xmin = 1e9, xmax = -1e9, ymin = 1e9, ymax = -1e9;
};

// Pixels u0..u1, v0..v1 (inclusive), out to their outer edges.
TileBounds tile_bounds(const PixelRays& rays, int u0, int v0, int u1, int v1) {
  TileBounds t;
  const double us[3] = {u0 - 0.5, u1 + 0.5, 0.5 * (u0 + u1)};
  const double vs[3] = {v0 - 0.5, v1 + 0.5, 0.5 * (v0 + v1)};
  for (int k = 0; k < 9; ++k) {  // the corners, the edges' middles and the centre
    const Eigen::Vector3d r = rays.at(us[k / 3], vs[k % 3]);
    t.xmin = std::min(t.xmin, r.x()), t.xmax = std::max(t.xmax, r.x());
    t.ymin = std::min(t.ymin, r.y()), t.ymax = std::max(t.ymax, r.y());
  }
  if (rays.distorted()) {  // distorted tile edges bulge: widen by a pixel
    const CameraIntrinsics& camera = rays.camera();
    t.xmin -= 1.0 / camera.fx, t.xmax += 1.0 / camera.fx;
    t.ymin -= 1.0 / camera.fy, t.ymax += 1.0 / camera.fy;
  }
  return t;
}

// Whether a box may show in the tile: rooms always; solid boxes by their
// projected bounds, or by their bounding sphere against the four side
// planes of the tile's frustum when a corner lies behind the camera.
bool box_may_show(const FrameBox& b, const TileBounds& t,
                  const std::array<Eigen::Vector3d, 4>& planes) {
  if (b.projected) return b.x1 >= t.xmin && b.x0 <= t.xmax && b.y1 >= t.ymin && b.y0 <= t.ymax;
  if (b.inside) return true;
  bool visible = true;
  for (const Eigen::Vector3d& n : planes)
    if (n.dot(b.centre_cam) < -b.radius) visible = false;
  return visible;
}

std::vector<int> tile_candidates(const std::vector<FrameBox>& boxes, const TileBounds& t) {
  const std::array<Eigen::Vector3d, 4> planes = {
      Eigen::Vector3d(1, 0, -t.xmin).normalized(), Eigen::Vector3d(-1, 0, t.xmax).normalized(),
      Eigen::Vector3d(0, 1, -t.ymin).normalized(), Eigen::Vector3d(0, -1, t.ymax).normalized()};
  std::vector<int> found;
  for (int i = 0; i < static_cast<int>(boxes.size()); ++i)
    if (box_may_show(boxes[i], t, planes)) found.push_back(i);
  // Solid boxes first, nearest possible depth first; rooms last.
  std::sort(found.begin(), found.end(), [&](int a, int b) {
    if (boxes[a].inside != boxes[b].inside) return boxes[b].inside;
    return boxes[a].z_min < boxes[b].z_min;
  });
  return found;
}

}  // namespace

PixelRays::PixelRays(const CameraIntrinsics& camera) : camera_(camera) {
  if (!camera.has_distortion()) return;
  const int width = camera.width, height = camera.height;
  std::vector<cv::Point2f> pixels;
  pixels.reserve(static_cast<size_t>(width) * height);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u)
      pixels.emplace_back(static_cast<float>(u), static_cast<float>(v));
  const std::vector<cv::Point2f> undistorted = undistort_pixels(camera, pixels);
  table_.resize(undistorted.size());
  for (size_t i = 0; i < undistorted.size(); ++i)
    table_[i] = {(undistorted[i].x - camera.cx) / camera.fx,
                 (undistorted[i].y - camera.cy) / camera.fy};
}

Eigen::Vector3d PixelRays::from_table(double u, double v) const {
  const int width = camera_.width, height = camera_.height;
  const double uc = std::clamp(u, 0.0, width - 1.001), vc = std::clamp(v, 0.0, height - 1.001);
  const int u0 = static_cast<int>(uc), v0 = static_cast<int>(vc);
  const double fu = uc - u0, fv = vc - v0;
  const Eigen::Vector2d& a = table_[static_cast<size_t>(v0) * width + u0];
  const Eigen::Vector2d& b = table_[static_cast<size_t>(v0) * width + u0 + 1];
  const Eigen::Vector2d& c = table_[static_cast<size_t>(v0 + 1) * width + u0];
  const Eigen::Vector2d& d = table_[static_cast<size_t>(v0 + 1) * width + u0 + 1];
  Eigen::Vector2d p = (1 - fv) * ((1 - fu) * a + fu * b) + fv * ((1 - fu) * c + fu * d);
  // Outside the table (sub-samples beyond the border) extrapolate linearly.
  p.x() += (u - uc) / camera_.fx;
  p.y() += (v - vc) / camera_.fy;
  return {p.x(), p.y(), 1.0};
}

std::vector<FrameBox> frame_boxes(const std::vector<TexturedBox>& boxes, const Pose& T_world_cam) {
  const Eigen::Vector3d light_world(0.3, -0.2, 2.4);
  std::vector<FrameBox> out;
  out.reserve(boxes.size());
  for (const TexturedBox& box : boxes) out.push_back(frame_box(box, T_world_cam, light_world));
  return out;
}

bool rooms_enclose_solids(const std::vector<TexturedBox>& boxes) {
  for (const TexturedBox& room : boxes) {
    if (!room.inside) continue;
    for (const TexturedBox& box : boxes)
      if (!box.inside && !box_inside_room(room, box)) return false;
  }
  return true;
}

TileCandidates::TileCandidates(int width, int height, int n_boxes)
    : tiles_x_((width + kTile - 1) / kTile),
      tiles_y_((height + kTile - 1) / kTile),
      n_boxes_(n_boxes),
      candidates_(static_cast<size_t>(tiles_x_) * tiles_y_ * std::max(1, n_boxes)),
      count_(static_cast<size_t>(tiles_x_) * tiles_y_, 0) {}

void TileCandidates::set(size_t tile, const std::vector<int>& boxes) {
  std::copy(boxes.begin(), boxes.end(), candidates_.begin() + tile * n_boxes_);
  count_[tile] = static_cast<int>(boxes.size());
}

TileCandidates cull_tiles(const std::vector<FrameBox>& boxes, const PixelRays& rays) {
  const int width = rays.camera().width, height = rays.camera().height;
  TileCandidates tiles(width, height, static_cast<int>(boxes.size()));
  constexpr int kTile = TileCandidates::kTile;
  for (int ty = 0; ty < tiles.tiles_y(); ++ty) {
    for (int tx = 0; tx < tiles.tiles_x(); ++tx) {
      const int u0 = tx * kTile, v0 = ty * kTile;
      const int u1 = std::min(width, u0 + kTile) - 1, v1 = std::min(height, v0 + kTile) - 1;
      const size_t tile = static_cast<size_t>(ty) * tiles.tiles_x() + tx;
      tiles.set(tile, tile_candidates(boxes, tile_bounds(rays, u0, v0, u1, v1)));
    }
  }
  return tiles;
}

}  // namespace rgbd::sim

#pragma once
// Internal to the simulator (rgbd_sim): what the renderer works out once per
// frame before casting rays: the rays through pixel positions, the boxes in
// the camera's frame, whether the rooms enclose the solid boxes, and per
// image tile the boxes a ray through it may hit.

#include <algorithm>
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "common/camera.hpp"
#include "common/sim/ray_cast.hpp"
#include "common/sim/synthetic_scene.hpp"
#include "common/types.hpp"

namespace rgbd::sim {

// Normalised rays (x, y, 1) through (fractional) pixel positions: analytic
// without lens distortion, else interpolated in a per-pixel table of the
// undistorted pixel centres.
class PixelRays {
 public:
  explicit PixelRays(const CameraIntrinsics& camera);
  Eigen::Vector3d at(double u, double v) const;
  bool distorted() const { return !table_.empty(); }
  const CameraIntrinsics& camera() const { return camera_; }

 private:
  Eigen::Vector3d from_table(double u, double v) const;

  const CameraIntrinsics& camera_;
  std::vector<Eigen::Vector2d> table_;  // row-major, one per pixel; empty = no distortion
};

inline Eigen::Vector3d PixelRays::at(double u, double v) const {
  if (table_.empty()) return {(u - camera_.cx) / camera_.fx, (v - camera_.cy) / camera_.fy, 1.0};
  return from_table(u, v);
}

// The scene's boxes as seen from a camera at T_world_cam, in the same order.
std::vector<FrameBox> frame_boxes(const std::vector<TexturedBox>& boxes, const Pose& T_world_cam);

// True when every solid box lies inside every room, so that a box hit hides
// the rooms (cast_ray's rooms_enclose).
bool rooms_enclose_solids(const std::vector<TexturedBox>& boxes);

// The image in kTile x kTile tiles, each with the boxes a ray through it may
// hit: solid boxes by nearest possible depth, rooms last (cast_ray's order).
class TileCandidates {
 public:
  static constexpr int kTile = 16;

  TileCandidates(int width, int height, int n_boxes);
  size_t tile_of(int u, int v) const {
    return static_cast<size_t>(v / kTile) * tiles_x_ + static_cast<size_t>(u / kTile);
  }
  const int* candidates(size_t tile) const { return &candidates_[tile * n_boxes_]; }
  int count(size_t tile) const { return count_[tile]; }
  int tiles_x() const { return tiles_x_; }
  int tiles_y() const { return tiles_y_; }
  // Replaces the candidates of a tile (at most n_boxes).
  void set(size_t tile, const std::vector<int>& boxes);

 private:
  int tiles_x_ = 0, tiles_y_ = 0, n_boxes_ = 0;
  std::vector<int> candidates_;  // n_boxes per tile
  std::vector<int> count_;
};

// A box is a candidate of a tile when its projected bounds, or else its
// bounding sphere, touch the tile's frustum (half a pixel of margin for
// edge sub-samples; a pixel more with lens distortion).
TileCandidates cull_tiles(const std::vector<FrameBox>& boxes, const PixelRays& rays);

}  // namespace rgbd::sim

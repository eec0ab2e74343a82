#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "common/camera.hpp"
#include "common/result.hpp"
#include "common/types.hpp"

namespace rgbd {

namespace sim {
struct SceneTextureViews;
}  // namespace sim

// The synthetic RGB-D world: textured boxes (a room seen from inside, a desk,
// boxes, wall panels) and a ray-casting renderer over them (the camera paths
// are in camera_path.hpp, the sensor effects in sensor_effects.hpp). World
// frame of the standard room: x right, y forward (towards the desk), z up,
// metres, floor at z = 0.

// One box with a procedural texture on each of its six faces.
struct TexturedBox {
  Pose T_world_box = Pose::Identity();            // centre and axes of the box in the world
  Eigen::Vector3d half_extents_m{0.5, 0.5, 0.5};  // half sizes along the box axes
  bool inside = false;     // true: a room, seen from within (only its inner faces)
  double texel_m = 0.005;  // texture resolution on the faces (metres per texel)
  // Faces never seen (index 2 * axis + (positive side ? 1 : 0)) get a tiny
  // texture, so hidden area costs no memory.
  std::array<bool, 6> hidden_faces{false, false, false, false, false, false};
};

// What the renderer does besides the plain ray cast.
struct RenderOptions {
  double min_depth_m = 0.1;   // nearer hits have depth 0 ("no measurement")
  double max_depth_m = 10.0;  // farther hits have depth 0
  int edge_subsamples = 3;    // n x n colour rays on pixels at object edges (1 = off)
};

// Colour (CV_8UC3, BGR) and depth (CV_16UC1, z-depth in the camera's units,
// 0 = no hit or out of range) of one view, registered pixel for pixel.
struct RenderedImages {
  cv::Mat color;
  cv::Mat depth;
};

// A set of textured boxes and the renderer over them. Rendering is const and
// may run from several threads at once.
class SyntheticScene {
 public:
  // The standard room around the camera: floor, four walls, ceiling (5 x 4.8
  // x 2.6 m), a desk with four boxes on it, five boxes and a shelf on the
  // floor, four panels on the walls. Everything the camera paths see lies
  // 0.5-4.5 m away. Textures are generated from seed.
  static SyntheticScene make_room(uint64_t seed);

  // The walking-robot lab of the "messor_*" scenes (the set-up of the PUT
  // RGB-D SLAM paper, section 4), world frame x right, y forward, z up,
  // metres: a 2 x 2 m flat terrain mockup centred at the origin, its walking
  // surface at z = 0 (a 3 cm board on the room floor, z = -0.03), 15 cm boards
  // along its edges, three low objects inside the lap and two in its corners;
  // around it, in a 6.4 x 6.0 x 2.83 m room, furniture and lab equipment seen
  // from 0.40 m high: a desk and two chairs on thin legs and a wheeled robot
  // (the details the paper's Fig. 4 loses to blur), a cabinet, low
  // cupboards, a rack, a radiator, cartons and a toolbox. What the walking
  // camera sees lies 0.36-4.35 m away (99.3 % of it beyond 0.45 m; only the
  // edge boards passed at 0.3 m come nearer). Textures are generated from
  // seed.
  static SyntheticScene make_mockup(uint64_t seed);

  // Adds a box; its textures are generated from seed (deterministic).
  void add_box(const TexturedBox& box, uint64_t seed);

  // Renders the view of a camera at T_world_cam (camera frame: x right, y
  // down, z forward). Lens distortion of the intrinsics is honoured. Fails on
  // invalid intrinsics.
  Result<RenderedImages> render(const CameraIntrinsics& camera, const Pose& T_world_cam,
                                const RenderOptions& options = {}) const;

  const std::vector<TexturedBox>& boxes() const { return boxes_; }
  // Memory of all textures and their mip levels, bytes.
  size_t texture_bytes() const;

 private:
  struct Face {
    std::vector<cv::Mat> levels;  // CV_8UC3 mip pyramid, level 0 first
    double texel_m = 0.005;
  };
  std::vector<TexturedBox> boxes_;
  std::vector<std::array<Face, 6>> faces_;  // parallel to boxes_
  // Fine grey detail (CV_8UC1 mip pyramid, 512 x 512, tiled at a quarter of a
  // face's texel) that fades in where a face texture is magnified, so that
  // near surfaces keep corners without multi-megabyte textures.
  std::vector<cv::Mat> detail_;

  // The textures as raw memory for the renderer's per-pixel lookups.
  sim::SceneTextureViews texture_views() const;
};

// Procedural texture (CV_8UC3, BGR) of width x height texels: multi-octave
// colour noise under a dead-leaves layer of polygons, discs, rings and bars at
// sizes from min_feature to max_feature texels. Non-periodic, rich in corners
// and blobs at every scale; deterministic from seed.
cv::Mat make_procedural_texture(int width, int height, uint64_t seed, double min_feature = 4.0,
                                double max_feature = 80.0);

}  // namespace rgbd

// Scene set-up: the textured boxes and the two worlds of the synthetic
// scenes (the standard room, the walking robot's lab).
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "common/sim/sim_random.hpp"
#include "common/sim/synthetic_scene.hpp"
#include "common/sim/texture_sampling.hpp"

namespace rgbd {

using sim::face_axis_u;
using sim::face_axis_v;
using sim::kDeg;
using sim::kDetailSize;
using sim::mix_seed;

namespace {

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

// The fine grey detail's mip pyramid (512 x 512 down to 4 x 4), from the
// first box's seed.
std::vector<cv::Mat> detail_pyramid(uint64_t seed) {
  cv::Mat detail;
  cv::cvtColor(
      make_procedural_texture(kDetailSize, kDetailSize, mix_seed(seed, 0xDE7A11ULL), 3.0, 48.0),
      detail, cv::COLOR_BGR2GRAY);
  std::vector<cv::Mat> levels{detail};
  while (levels.back().cols > 4) {
    cv::Mat down;
    cv::resize(levels.back(), down, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
    levels.push_back(down);
  }
  return levels;
}

// A face texture's mip pyramid, halved (Gaussian) down to 4 texels across.
std::vector<cv::Mat> mip_pyramid(const cv::Mat& level0) {
  std::vector<cv::Mat> levels{level0};
  while (std::min(levels.back().cols, levels.back().rows) > 4) {
    cv::Mat down;
    cv::pyrDown(levels.back(), down);
    levels.push_back(down);
  }
  return levels;
}

// Texel size of face f: the box's, or one texel over a quarter of the box
// for a hidden face's 4 x 4 texture.
double face_texel_m(const TexturedBox& box, int f) {
  return box.hidden_faces[f] ? 2.0 * box.half_extents_m.maxCoeff() / 4.0 : box.texel_m;
}

// Level 0 of face f's texture: uniform grey 4 x 4 for a hidden face, else
// procedural at the box's texel size with features from ~1 cm (or 3.5
// texels) to a third of the face, at most 40 cm.
cv::Mat face_texture(const TexturedBox& box, int f, uint64_t seed) {
  if (box.hidden_faces[f]) return cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(128));
  const int axis = f / 2;
  const double su = 2.0 * box.half_extents_m[face_axis_u(axis)];
  const double sv = 2.0 * box.half_extents_m[face_axis_v(axis)];
  const int w = std::max(2, static_cast<int>(std::ceil(su / box.texel_m)));
  const int h = std::max(2, static_cast<int>(std::ceil(sv / box.texel_m)));
  const double min_feature = std::max(3.5, 0.01 / box.texel_m);
  const double max_feature =
      std::max(min_feature, std::min(std::min(w, h) / 3.0, 0.4 / box.texel_m));
  return make_procedural_texture(w, h, mix_seed(seed, static_cast<uint64_t>(f)), min_feature,
                                 max_feature);
}

// Adds upright boxes (see upright_box) to a scene; the texture seed of each
// comes from the world seed and the order of adding.
class BoxAdder {
 public:
  BoxAdder(SyntheticScene& scene, uint64_t world_seed) : scene_(scene), world_seed_(world_seed) {}
  void operator()(const Eigen::Vector3d& centre, const Eigen::Vector3d& half, double yaw_deg,
                  double texel_m, int hidden, bool inside = false) {
    scene_.add_box(upright_box(centre, half, yaw_deg, texel_m, hidden, inside),
                   mix_seed(world_seed_, ++salt_));
  }

 private:
  SyntheticScene& scene_;
  uint64_t world_seed_;
  uint64_t salt_ = 0;
};

using V = Eigen::Vector3d;

// Hidden faces, by index 2 * axis + (positive side): what rests on the floor
// (kBottom) or against a wall is never seen and gets no texture memory; in
// the walking robot's lab neither is what the camera, never higher than
// 0.41 m, cannot see (kTop: tops above it, the ceiling; the outside of the
// mockup's boards).
constexpr int kBottom = 1 << 4;
constexpr int kTop = 1 << 5;
constexpr double kLabFloor = -0.03;  // the lab's floor; the mockup's surface is z = 0

// A part of a piece of furniture placed at (x, y) turned by yaw: offsets in
// the piece's own frame.
V place(double x, double y, double yaw_deg, double dx, double dy, double z) {
  const double c = std::cos(yaw_deg * kDeg), s = std::sin(yaw_deg * kDeg);
  return V(x + c * dx - s * dy, y + s * dx + c * dy, z);
}

// The walking robot's lab (make_mockup), in the order its boxes are added
// (which draws their textures).

// The room, the mockup with its edge boards, and the objects on it.
void add_lab_room_and_mockup(BoxAdder& add) {
  // The room: x in [-3.2, 3.2], y in [-3.0, 3.0], z in [-0.03, 2.8].
  add(V(0.0, 0.0, 0.5 * (2.8 + kLabFloor)), V(3.2, 3.0, 0.5 * (2.8 - kLabFloor)), 0.0, 0.0125, kTop,
      true);
  // The mockup: a 3 cm board with a fine texture (the ground 0.41 m ahead is
  // seen at ~1 mm per pixel), its sides hidden behind the 15 cm edge boards.
  constexpr int kSides = 15;
  add(V(0.0, 0.0, 0.5 * kLabFloor), V(1.0, 1.0, -0.5 * kLabFloor), 0.0, 0.003, kBottom | kSides);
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
}

// A chair at (x, y) turned by yaw: seat, four thin legs, backrest.
void add_chair(BoxAdder& add, double x, double y, double yaw_deg) {
  add(place(x, y, yaw_deg, 0, 0, 0.45), V(0.21, 0.21, 0.02), yaw_deg, 0.004, kTop);
  for (double dx : {-0.18, 0.18})
    for (double dy : {-0.18, 0.18})
      add(place(x, y, yaw_deg, dx, dy, 0.5 * (0.43 + kLabFloor)),
          V(0.015, 0.015, 0.5 * (0.43 - kLabFloor)), yaw_deg, 0.003, kBottom);
  add(place(x, y, yaw_deg, 0, 0.2, 0.72), V(0.2, 0.015, 0.25), yaw_deg, 0.004, kTop);
}

// A desk against the far wall and two chairs.
void add_lab_desk_and_chairs(BoxAdder& add) {
  // A desk against the far wall: its top (seen from below) on four legs.
  add(V(0.3, 2.55, 0.72), V(0.8, 0.4, 0.02), 0.0, 0.005, kTop);
  for (double dx : {-0.76, 0.76})
    for (double dy : {-0.36, 0.36})
      add(V(0.3 + dx, 2.55 + dy, 0.5 * (0.70 + kLabFloor)),
          V(0.025, 0.025, 0.5 * (0.70 - kLabFloor)), 0.0, 0.004, kBottom);
  // Two chairs.
  add_chair(add, 0.5, 1.85, 0.0);
  add_chair(add, -1.6, -1.9, 140.0);
}

// A wheeled robot: body on four wheels, a sensor box on top.
void add_lab_robot(BoxAdder& add) {
  const double robot_x = -1.75, robot_y = 1.5, robot_yaw = 30.0;
  add(place(robot_x, robot_y, robot_yaw, 0, 0, 0.15), V(0.25, 0.19, 0.11), robot_yaw, 0.004,
      kBottom);
  for (double dx : {-0.13, 0.13})
    for (double dy : {-0.22, 0.22})
      add(place(robot_x, robot_y, robot_yaw, dx, dy, kLabFloor + 0.1), V(0.1, 0.025, 0.1),
          robot_yaw, 0.003, kBottom);
  add(place(robot_x, robot_y, robot_yaw, 0.05, 0, 0.32), V(0.1, 0.08, 0.06), robot_yaw, 0.003,
      kBottom);
}

// Furniture against the walls and boxes on the floor.
void add_lab_wall_and_floor_items(BoxAdder& add) {
  // Against the walls (the face at the wall hidden): a cabinet, low
  // cupboards, a rack, a radiator, a chart.
  add(V(-2.95, -0.6, 0.5 * (1.77 + kLabFloor)), V(0.25, 0.6, 0.5 * (1.77 - kLabFloor)), 0.0, 0.006,
      kBottom | kTop | 1 << 0);
  add(V(0.4, -2.78, 0.5 * (0.87 + kLabFloor)), V(1.1, 0.22, 0.5 * (0.87 - kLabFloor)), 0.0, 0.006,
      kBottom | kTop | 1 << 2);
  add(V(2.88, 0.6, 0.5 * (1.17 + kLabFloor)), V(0.3, 0.35, 0.5 * (1.17 - kLabFloor)), 0.0, 0.006,
      kBottom | kTop | 1 << 1);
  add(V(3.17, -1.2, 0.45), V(0.03, 0.5, 0.3), 0.0, 0.005, kTop | 1 << 1);
  add(V(-3.185, 1.4, 0.6), V(0.015, 0.6, 0.4), 0.0, 0.006, kTop | 1 << 0);
  // On the floor: cartons, a toolbox, a bucket-sized box.
  add(V(2.3, -1.9, kLabFloor + 0.25), V(0.3, 0.25, 0.25), 15.0, 0.006, kBottom);
  add(V(2.2, 2.0, kLabFloor + 0.2), V(0.25, 0.35, 0.2), -25.0, 0.006, kBottom);
  add(V(-2.2, -2.2, kLabFloor + 0.3), V(0.35, 0.3, 0.3), 35.0, 0.006, kBottom);
  add(V(-0.5, -1.7, kLabFloor + 0.12), V(0.25, 0.12, 0.12), 5.0, 0.004, kBottom);
  add(V(1.6, 1.4, kLabFloor + 0.18), V(0.15, 0.15, 0.18), 0.0, 0.004, kBottom);
}

}  // namespace

void SyntheticScene::add_box(const TexturedBox& box, uint64_t seed) {
  if (detail_.empty()) detail_ = detail_pyramid(seed);
  std::array<Face, 6> faces;
  cv::parallel_for_(cv::Range(0, 6), [&](const cv::Range& range) {
    for (int f = range.start; f < range.end; ++f) {
      faces[f].texel_m = face_texel_m(box, f);
      faces[f].levels = mip_pyramid(face_texture(box, f, seed));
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
  BoxAdder add(scene, seed);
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
  // A distinct stream from make_room's, so the two worlds differ for one seed.
  BoxAdder add(scene, mix_seed(seed, 0x4D6573736F72ULL));
  add_lab_room_and_mockup(add);
  add_lab_desk_and_chairs(add);
  add_lab_robot(add);
  add_lab_wall_and_floor_items(add);
  return scene;
}

}  // namespace rgbd

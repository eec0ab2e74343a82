#pragma once
// Internal to the simulator (rgbd_sim): the boxes of one frame and a ray
// against them.

#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace rgbd::sim {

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

}  // namespace rgbd::sim

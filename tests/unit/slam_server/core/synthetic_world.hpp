#pragma once

// A synthetic feature world for the back-end tests: keyframes on an arc of a
// small circle looking outwards at points in a thick cylindrical shell, noisy
// measurements drawn from the depth-noise model, perturbed initial poses.

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "common/camera.hpp"
#include "slam_server/core/backend.hpp"
#include "slam_server/core/depth_noise_model.hpp"
#include "slam_server/core/graph_types.hpp"

namespace rgbd::slam::testing {

constexpr double kDegToRad = M_PI / 180.0;

struct WorldSpec {
  int num_keyframes = 20;
  int num_points = 400;
  double arc_deg = 30.0;         // arc the keyframes span
  double camera_radius_m = 0.3;  // radius of the keyframes' circle
  double point_radius_min_m =
      1.5;  // depths of about 1.2 - 2.2 m  // the shell of points around the circle's centre
  double point_radius_max_m = 2.5;
  double point_height_m = 0.8;      // points within +-this of the circle's plane
  double point_margin_deg = 20.0;   // points extend this far beyond the arc's ends
  int max_measurements_per_kf = 0;  // 0: every visible point
  uint32_t seed = 7;
};

struct SyntheticWorld {
  CameraIntrinsics camera;
  std::vector<Pose> T_world_kf;          // ground truth, index = keyframe id
  std::vector<Eigen::Vector3d> p_world;  // ground truth, index = feature id
};

struct NoiseSpec {
  DepthNoiseConfig depth;
  bool measurement_noise = true;
  double outlier_fraction = 0.0;     // share of measurements replaced by gross errors
  double pose_translation_m = 0.05;  // initial pose error, random direction
  double pose_rotation_deg = 3.0;    // initial pose error, random axis
  uint32_t seed = 11;
};

inline Eigen::Vector3d random_unit(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d v(n(rng), n(rng), n(rng));
  return v.normalized();
}

inline SyntheticWorld make_world(const WorldSpec& spec) {
  SyntheticWorld world;
  world.camera.fx = world.camera.fy = 525.0;
  world.camera.cx = 319.5;
  world.camera.cy = 239.5;
  std::mt19937 rng(spec.seed);
  const double arc = spec.arc_deg * kDegToRad;
  for (int i = 0; i < spec.num_keyframes; ++i) {
    const double phi = spec.num_keyframes > 1 ? -arc / 2 + arc * i / (spec.num_keyframes - 1) : 0.0;
    const Eigen::Vector3d forward(std::cos(phi), 0.0, std::sin(phi));
    const Eigen::Vector3d down(0.0, 1.0, 0.0);
    Pose T = Pose::Identity();
    T.linear().col(0) = down.cross(forward);
    T.linear().col(1) = down;
    T.linear().col(2) = forward;
    T.translation() = spec.camera_radius_m * forward;
    world.T_world_kf.push_back(T);
  }
  const double margin = spec.point_margin_deg * kDegToRad;
  const double span = std::min(arc + 2 * margin, 2 * M_PI);
  std::uniform_real_distribution<double> angle(-span / 2, span / 2);
  std::uniform_real_distribution<double> radius(spec.point_radius_min_m, spec.point_radius_max_m);
  std::uniform_real_distribution<double> height(-spec.point_height_m, spec.point_height_m);
  for (int j = 0; j < spec.num_points; ++j) {
    const double a = angle(rng);
    const double r = radius(rng);
    world.p_world.emplace_back(r * std::cos(a), height(rng), r * std::sin(a));
  }
  return world;
}

inline Pose perturb(const Pose& T, double translation_m, double rotation_deg, std::mt19937& rng) {
  Pose out = T;
  out.translation() += translation_m * random_unit(rng);
  out.linear() =
      (Eigen::AngleAxisd(rotation_deg * kDegToRad, random_unit(rng)) * T.rotation()).eval();
  return out;
}

// One keyframe update per keyframe; keyframe 0 is fixed and exact, the others
// start perturbed. Each feature is anchored at the first keyframe that sees
// it and starts at that keyframe's noisy measurement.
inline std::vector<KeyframeUpdate> make_updates(const SyntheticWorld& world, const WorldSpec& spec,
                                                const NoiseSpec& noise) {
  std::mt19937 rng(noise.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::map<FeatureId, KeyframeId> anchor_of;
  std::vector<KeyframeUpdate> updates;
  for (size_t i = 0; i < world.T_world_kf.size(); ++i) {
    KeyframeUpdate u;
    u.keyframe.id = static_cast<KeyframeId>(i);
    u.keyframe.stamp_ns = static_cast<int64_t>(i) * 100'000'000;
    u.keyframe.fixed = i == 0;
    u.keyframe.T_world_kf = i == 0 ? world.T_world_kf[i]
                                   : perturb(world.T_world_kf[i], noise.pose_translation_m,
                                             noise.pose_rotation_deg, rng);
    const Pose T_kf_world = world.T_world_kf[i].inverse();
    std::vector<FeatureId> visible;
    for (size_t j = 0; j < world.p_world.size(); ++j) {
      const Eigen::Vector3d p_kf = T_kf_world * world.p_world[j];
      if (p_kf.z() < 0.3 || p_kf.z() > 5.0) continue;
      if (!world.camera.in_image(world.camera.project(p_kf), 5.0)) continue;
      visible.push_back(static_cast<FeatureId>(j));
    }
    if (spec.max_measurements_per_kf > 0 &&
        static_cast<int>(visible.size()) > spec.max_measurements_per_kf) {
      std::shuffle(visible.begin(), visible.end(), rng);
      visible.resize(spec.max_measurements_per_kf);
      std::sort(visible.begin(), visible.end());
    }
    for (FeatureId j : visible) {
      const Eigen::Vector3d p_kf = T_kf_world * world.p_world[j];
      const Eigen::Vector2d px = world.camera.project(p_kf);
      double u_px = px.x(), v_px = px.y(), z = p_kf.z();
      if (noise.measurement_noise) {
        u_px += noise.depth.pixel_sigma * normal(rng);
        v_px += noise.depth.pixel_sigma * normal(rng);
        z += noise.depth.depth_sigma_at_1m * z * z * normal(rng);
      }
      FeatureMeasurement m;
      m.keyframe = u.keyframe.id;
      m.feature = j;
      m.p_kf = world.camera.backproject(u_px, v_px, z);
      m.information = *point_information(world.camera, u_px, v_px, z, noise.depth);
      if (uniform(rng) < noise.outlier_fraction)
        m.p_kf += (0.2 + 0.3 * uniform(rng)) * random_unit(rng);
      if (!anchor_of.count(j)) {
        anchor_of[j] = u.keyframe.id;
        u.new_features.push_back({j, u.keyframe.id, m.p_kf});
      }
      u.measurements.push_back(m);
    }
    updates.push_back(std::move(u));
  }
  return updates;
}

inline PoseGraph to_graph(const std::vector<KeyframeUpdate>& updates) {
  PoseGraph graph;
  for (const KeyframeUpdate& u : updates) {
    graph.keyframes[u.keyframe.id] = u.keyframe;
    for (const GraphFeature& f : u.new_features) graph.features[f.id] = f;
    graph.measurements.insert(graph.measurements.end(), u.measurements.begin(),
                              u.measurements.end());
    graph.pose_constraints.insert(graph.pose_constraints.end(), u.pose_constraints.begin(),
                                  u.pose_constraints.end());
  }
  return graph;
}

struct PoseErrors {
  double max_translation_m = 0.0;
  double max_rotation_deg = 0.0;
};

inline double rotation_deg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle() / kDegToRad;
}

inline PoseErrors pose_errors(const std::map<KeyframeId, Pose>& estimate,
                              const std::vector<Pose>& truth) {
  PoseErrors e;
  for (const auto& [id, T] : estimate) {
    const Pose& T_true = truth.at(id);
    e.max_translation_m =
        std::max(e.max_translation_m, (T.translation() - T_true.translation()).norm());
    e.max_rotation_deg =
        std::max(e.max_rotation_deg, rotation_deg(T_true.rotation().transpose() * T.rotation()));
  }
  return e;
}

inline std::map<KeyframeId, Pose> poses_of(const PoseGraph& graph) {
  std::map<KeyframeId, Pose> out;
  for (const auto& [id, kf] : graph.keyframes) out[id] = kf.T_world_kf;
  return out;
}

}  // namespace rgbd::slam::testing

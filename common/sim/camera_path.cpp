// The camera paths of the synthetic scenes and their frame timing.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "common/sim/camera_path.hpp"
#include "common/sim/path_geometry.hpp"
#include "common/sim/sim_random.hpp"

namespace rgbd {

using sim::camera_on_mast;
using sim::kDeg;
using sim::kPi;
using sim::lap_point;
using sim::LapPoint;
using sim::look_along;
using sim::mix_seed;
using sim::Rng;

// ------------------------------------------------------------------- timing

int64_t synthetic_stamp_ns(size_t index) {
  // Whole microseconds: frame i at round(i * 1e6 / 30) us.
  const int64_t us = (static_cast<int64_t>(index) * 1'000'000 + 15) / 30;
  return kSyntheticStartStampNs + us * 1000;
}

double synthetic_time_s(size_t index) {
  return static_cast<double>(synthetic_stamp_ns(index) - kSyntheticStartStampNs) * 1e-9;
}

namespace sim {

// Camera-in-world attitude looking along forward with the world z axis up.
Eigen::Matrix3d look_along(const Eigen::Vector3d& forward) {
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x, R.col(1) = y, R.col(2) = z;
  return R;
}

}  // namespace sim

namespace {

// The sweep shape: 0 -> +1 -> -1 -> 0 over s in [0, 1], zero slope at both
// ends; three harmonics chosen to minimise the peak slope (6.245).
double sweep_shape(double s) {
  constexpr double b1 = 0.8262, b2 = -0.2479, b3 = -(b1 + 2.0 * b2) / 3.0;
  constexpr double kPeak = 0.99995587;  // max of the sum, so the shape peaks at exactly 1
  return (b1 * std::sin(2 * kPi * s) + b2 * std::sin(4 * kPi * s) + b3 * std::sin(6 * kPi * s)) /
         kPeak;
}

}  // namespace

Result<CameraPath> CameraPath::make(const std::string& scene, uint64_t seed) {
  CameraPath path;
  path.scene_ = scene;
  Rng rng(mix_seed(seed, 0x7061746855ULL));
  const auto wave = [&](double amplitude, double hz, double jitter) {
    return Wave{amplitude, 2.0 * kPi * hz * rng.uniform(1.0 - jitter, 1.0 + jitter),
                rng.uniform(0.0, 2.0 * kPi)};
  };
  if (scene == "desk") {
    const Eigen::Vector3d position(0.0, 0.0, 1.35), target(0.0, 1.1, 0.78);
    path.base_.linear() = look_along(target - position);
    path.base_.translation() = position;
    path.position_waves_[0] = {wave(0.10, 0.13, 0.1), wave(0.03, 0.37, 0.1)};
    path.position_waves_[1] = {wave(0.06, 0.11, 0.1), wave(0.02, 0.29, 0.1)};
    path.position_waves_[2] = {wave(0.04, 0.17, 0.1), wave(0.015, 0.41, 0.1)};
    for (auto& axis : path.rotation_waves_)
      axis = {wave(2.5 * kDeg, 0.19, 0.1), wave(1.0 * kDeg, 0.53, 0.1)};
    return path;
  }
  if (scene == "rotation") {
    path.base_.linear() =
        look_along(Eigen::Vector3d(0.0, std::cos(10 * kDeg), -std::sin(10 * kDeg)));
    path.base_.translation() = Eigen::Vector3d(0.0, 0.0, 1.3);
    for (auto& axis : path.position_waves_) axis = {wave(0.02, 0.3, 1.0 / 3.0)};
    for (auto& axis : path.rotation_waves_) axis = {wave(0.2 * kDeg, 1.3, 0.2 / 1.3)};
    for (int k = 0; k < 12; ++k) path.sweep_signs_.push_back(rng.uniform() < 0.5 ? -1.0 : 1.0);
    return path;
  }
  if (std::optional<HexapodGait> gait = walking_gait(scene)) {
    path.walking_ = true;
    path.gait_ = *gait;
    // Whole gait cycles per lap (the step shortened or stretched a little),
    // so that laps repeat.
    const int cycle = std::lcm(gait->pitch_period_steps, gait->roll_period_steps);
    const double lap = walking_lap_length_m();
    const long cycles = std::max(1L, std::lround(lap / (gait->step_m * cycle)));
    path.gait_.step_m = lap / static_cast<double>(cycles * cycle);
    path.step_hz_ = gait->speed_mps / path.gait_.step_m;
    const double straight = kWalkLapSideM - 2.0 * kWalkCornerRadiusM;
    const double quarter = straight + 0.5 * kPi * kWalkCornerRadiusM;
    path.start_s_m_ = rng.below(4) * quarter + 0.5 * straight;
    path.start_steps_ = rng.uniform();
    path.shake_seed_ = rng.next_u64();
    const LapPoint start = lap_point(path.start_s_m_);
    Pose T_world_trunk = Pose::Identity();
    T_world_trunk.linear() =
        Eigen::AngleAxisd(start.heading, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T_world_trunk.translation() =
        Eigen::Vector3d(start.xy.x(), start.xy.y(), kWalkCameraHeightM - kWalkMastM);
    path.base_ = T_world_trunk * camera_on_mast();
    return path;
  }
  return Result<CameraPath>::failure(
      "unknown synthetic scene '" + scene +
      "' (known: desk, rotation, messor_tripod95, messor_tripod45, messor_crawl)");
}

Pose CameraPath::pose_at(double t_s) const {
  if (walking_) return walking_pose_at(t_s);
  const auto eval = [t_s](const std::vector<Wave>& waves) {
    double sum = 0.0;
    for (const Wave& w : waves) sum += w.amplitude * std::sin(w.omega * t_s + w.phase);
    return sum;
  };
  Eigen::Vector3d offset, rotation_vector;
  for (int i = 0; i < 3; ++i) {
    offset[i] = eval(position_waves_[i]);
    rotation_vector[i] = eval(rotation_waves_[i]);
  }
  Eigen::Matrix3d R_base_cam = Eigen::Matrix3d::Identity();
  if (scene_ == "rotation" && !sweep_signs_.empty()) {
    const double segment = std::floor(t_s / kRotationSweepS);
    const double s = t_s / kRotationSweepS - segment;
    const long k = static_cast<long>(segment);
    const long n_signs = static_cast<long>(sweep_signs_.size());
    const double sign = sweep_signs_[static_cast<size_t>(((k % n_signs) + n_signs) % n_signs)];
    // Camera axes in the order yaw (y), pitch (x), roll (z).
    static const int kAxes[3] = {1, 0, 2};
    const int axis = kAxes[((k % 3) + 3) % 3];
    const double angle = sign * kRotationAmplitudeDeg * kDeg * sweep_shape(s);
    R_base_cam = Eigen::AngleAxisd(angle, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
  }
  const double tremor = rotation_vector.norm();
  if (tremor > 0.0)
    R_base_cam =
        R_base_cam * Eigen::AngleAxisd(tremor, rotation_vector / tremor).toRotationMatrix();
  Pose pose = Pose::Identity();
  pose.linear() = base_.linear() * R_base_cam;
  pose.translation() = base_.translation() + offset;
  return pose;
}

}  // namespace rgbd

// The walking scenes: the hexapod's gaits, the lap, and the trunk's motion
// along it.
#include <algorithm>
#include <cmath>

#include "common/sim/camera_path.hpp"
#include "common/sim/path_geometry.hpp"
#include "common/sim/sim_random.hpp"

namespace rgbd {

using sim::kDeg;
using sim::kPi;

namespace sim {

LapPoint lap_point(double s) {
  constexpr double r = kWalkCornerRadiusM;
  constexpr double straight = kWalkLapSideM - 2.0 * r;
  const double quarter = straight + 0.5 * kPi * r;
  const double lap = 4.0 * quarter;
  double u = std::fmod(s, lap);
  if (u < 0.0) u += lap;
  const int j = std::min(3, static_cast<int>(u / quarter));
  u -= j * quarter;
  // Quarter 0: the side y = -side/2 walked along +x, then the arc turning
  // left into the side x = +side/2; quarter j is quarter 0 turned j * 90 deg.
  Eigen::Vector2d p;
  double heading;
  if (u < straight) {
    p = Eigen::Vector2d(-0.5 * straight + u, -0.5 * kWalkLapSideM);
    heading = 0.0;
  } else {
    const double theta = -0.5 * kPi + (u - straight) / r;
    p = Eigen::Vector2d(0.5 * straight + r * std::cos(theta),
                        -0.5 * straight + r * std::sin(theta));
    heading = theta + 0.5 * kPi;
  }
  const Eigen::Rotation2Dd turn(0.5 * kPi * j);
  return {turn * p, heading + 0.5 * kPi * j};
}

Pose camera_on_mast() {
  Pose T_trunk_cam = Pose::Identity();
  T_trunk_cam.linear() = look_along(
      Eigen::Vector3d(std::cos(kWalkTiltDeg * kDeg), 0.0, -std::sin(kWalkTiltDeg * kDeg)));
  T_trunk_cam.translation() = Eigen::Vector3d(0.0, 0.0, kWalkMastM);
  return T_trunk_cam;
}

}  // namespace sim

using sim::camera_on_mast;
using sim::lap_point;
using sim::LapPoint;
using sim::mix_seed;
using sim::Rng;

double walking_lap_length_m() {
  return 4.0 * (kWalkLapSideM - 2.0 * kWalkCornerRadiusM) + 2.0 * kPi * kWalkCornerRadiusM;
}

std::optional<HexapodGait> walking_gait(const std::string& scene) {
  HexapodGait g;
  if (scene == "messor_tripod95" || scene == "messor_tripod45") {
    const bool fast = scene == "messor_tripod95";
    g.name = "tripod";
    g.speed_mps = (fast ? 0.95 : 0.45) * 0.16;
    g.step_m = 0.10;
    g.swing_fraction = 0.75;
    g.pitch_period_steps = 1;
    g.roll_period_steps = 2;
    g.bounce_m = 0.005;
    g.pitch_deg = 1.0;
    g.roll_deg = 1.5;
    g.yaw_deg = 0.8;
    g.surge = 0.15;
    g.vibration_deg = fast ? 1.3 : 0.6;
    g.vibration_hz = 7.0;
    return g;
  }
  if (scene == "messor_crawl") {
    g.name = "crawl";
    g.speed_mps = 0.05;
    g.step_m = 0.02;
    g.swing_fraction = 0.5;
    g.pitch_period_steps = 3;
    g.roll_period_steps = 6;
    g.bounce_m = 0.0015;
    g.pitch_deg = 0.4;
    g.roll_deg = 0.6;
    g.yaw_deg = 0.0;
    g.surge = 0.05;
    g.vibration_deg = 0.12;
    g.vibration_hz = 7.0;
    return g;
  }
  return std::nullopt;
}

double CameraPath::lap_period_s() const {
  return walking_ ? walking_lap_length_m() / gait_.speed_mps : 0.0;
}

GaitPhase CameraPath::gait_at(double t_s) const {
  GaitPhase phase;
  if (!walking_) return phase;
  const double steps = start_steps_ + step_hz_ * t_s;
  const double k = std::floor(steps);
  phase.step = static_cast<long>(k);
  phase.phase = steps - k;
  phase.swing = phase.phase < gait_.swing_fraction;
  if (phase.swing) {
    const double e = std::sin(kPi * phase.phase / gait_.swing_fraction);
    phase.envelope = e * e;
  }
  return phase;
}

Pose CameraPath::walking_pose_at(double t_s) const {
  const HexapodGait& g = gait_;
  const double steps = start_steps_ + step_hz_ * t_s;
  // Zero in the middle of the swing of step 0: the trunk sags lowest there
  // (three legs, or five, carry it) and is highest in the support phase.
  const double from_mid_swing = steps - 0.5 * g.swing_fraction;
  const double start_from_mid_swing = start_steps_ - 0.5 * g.swing_fraction;
  // Speed v (1 + surge cos(2 pi from_mid_swing)), fastest mid-swing.
  const double surge_m = g.surge * g.speed_mps / (2.0 * kPi * step_hz_);
  const double s =
      start_s_m_ + g.speed_mps * t_s +
      surge_m * (std::sin(2.0 * kPi * from_mid_swing) - std::sin(2.0 * kPi * start_from_mid_swing));
  const LapPoint lap = lap_point(s);
  const double bounce = -g.bounce_m * std::cos(2.0 * kPi * from_mid_swing);
  double pitch = g.pitch_deg * kDeg * std::sin(2.0 * kPi * from_mid_swing / g.pitch_period_steps);
  double roll = g.roll_deg * kDeg * std::cos(2.0 * kPi * from_mid_swing / g.roll_period_steps);
  double yaw = g.yaw_deg * kDeg * std::sin(2.0 * kPi * from_mid_swing / g.roll_period_steps);
  const GaitPhase phase = gait_at(t_s);
  if (phase.envelope > 0.0 && g.vibration_deg > 0.0) {
    // The shake of this step: its own strength and phases, from the seed.
    Rng rng(mix_seed(shake_seed_, static_cast<uint64_t>(phase.step)));
    const double amplitude = g.vibration_deg * kDeg * rng.uniform(0.7, 1.3) * phase.envelope;
    const double arg = 2.0 * kPi * g.vibration_hz * phase.phase / step_hz_;
    pitch += amplitude * std::sin(arg + rng.uniform(0.0, 2.0 * kPi));
    roll += amplitude * std::sin(arg + rng.uniform(0.0, 2.0 * kPi));
    yaw += 0.7 * amplitude * std::sin(arg + rng.uniform(0.0, 2.0 * kPi));
  }
  Pose T_world_trunk = Pose::Identity();
  T_world_trunk.linear() = (Eigen::AngleAxisd(lap.heading + yaw, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                               .toRotationMatrix();
  T_world_trunk.translation() =
      Eigen::Vector3d(lap.xy.x(), lap.xy.y(), kWalkCameraHeightM - kWalkMastM + bounce);
  static const Pose kTrunkCam = camera_on_mast();
  return T_world_trunk * kTrunkCam;
}

}  // namespace rgbd

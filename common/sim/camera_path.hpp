#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/result.hpp"
#include "common/types.hpp"

namespace rgbd {

// The camera motion of the synthetic scenes: frame timing, the hand-held
// "desk" and "rotation" paths, and the walking robot's gait and lap.

// Frame timing of the synthetic sources: 30 Hz from a fixed TUM-like epoch
// (1e9 s), on whole microseconds so that TUM text files hold stamps exactly.
constexpr double kSyntheticRateHz = 30.0;
constexpr int64_t kSyntheticStartStampNs = 1'000'000'000LL * 1'000'000'000LL;
// Stamp of frame index (ns); depth has the same stamp.
int64_t synthetic_stamp_ns(size_t index);
// Time of frame index since the first frame, seconds.
double synthetic_time_s(size_t index);

// The trunk motion of a hexapod gait, for the walking scenes ("messor_*").
// A step is the swing of one leg group (a tripod of three legs in the tripod
// gait, a single leg in the crawl): in the first swing_fraction of the step
// those legs are in the air and fewer legs carry the trunk (the swing
// phase), in the rest all six stand (the support phase). The trunk advances
// at speed_mps with a surge at the step frequency; bounce and pitch repeat
// every pitch_period_steps (bounce every step), roll and yaw every
// roll_period_steps (the side that carries the trunk alternates). On top, in
// the swing phase only, the trunk and mast shake (the paper's "quite large
// amplitude vibrations ... in the swing phase of the fast tripod gait"):
// pitch, roll and yaw at vibration_hz with amplitudes vibration_deg x (1, 1,
// 0.7) (three feet tip the trunk about the triangle's edges, which run along
// and across it, and the legs' hip joints let it twist), under a sin^2
// envelope over the swing, scaled per step by a factor of 0.7-1.3 and with
// phases drawn from the seed.
struct HexapodGait {
  std::string name;             // "tripod" or "crawl"
  double speed_mps = 0.0;       // mean forward speed of the trunk
  double step_m = 0.0;          // advance per step, nominal (a lap holds whole gait cycles)
  double swing_fraction = 0.5;  // part of a step in the swing phase
  int pitch_period_steps = 1;   // steps per pitch period
  int roll_period_steps = 2;    // steps per roll and yaw period
  double bounce_m = 0.0;        // amplitude (half peak-to-peak) of the vertical bounce
  double pitch_deg = 0.0;       // amplitude of the smooth pitch oscillation
  double roll_deg = 0.0;        // amplitude of the smooth roll oscillation
  double yaw_deg = 0.0;         // amplitude of the smooth yaw oscillation
  double surge = 0.0;           // amplitude of the speed oscillation, relative to speed_mps
  double vibration_deg = 0.0;   // pitch amplitude of the swing-phase shake
  double vibration_hz = 0.0;    // frequency of the swing-phase shake
};

// Where a walking path is in its gait at some time.
struct GaitPhase {
  long step = 0;       // step index (step 0 holds the path's t = 0)
  double phase = 0.0;  // position in the step, [0, 1)
  bool swing = false;  // phase < swing_fraction
  // The swing shake's envelope: 0 at the ends of the swing and in the
  // support phase, 1 mid-swing.
  double envelope = 0.0;
};

// The walking scenes' set-up (section 2.4 and 4 of the paper): the camera
// 0.40 m above the walking surface in the neutral posture, on a mast 0.25 m
// above the trunk's centre (the trunk's roll and pitch move it sideways by
// the lever), tilted down 20 deg (the ground from 0.41 m ahead to the
// horizon, objects up to 0.64 m high 3 m away); laps counter-clockwise
// around a 1.4 x 1.4 m square centred on the mockup (0.3 m from its edge
// boards, room for a ~0.45 m wide robot), turning on 0.25 m arcs at the
// corners (a 5.17 m lap); exposure time of the colour and depth images 20 ms
// (auto exposure in an indoor lab), over which the motion blur is computed.
constexpr double kWalkCameraHeightM = 0.40;
constexpr double kWalkMastM = 0.25;
constexpr double kWalkTiltDeg = 20.0;
constexpr double kWalkLapSideM = 1.4;
constexpr double kWalkCornerRadiusM = 0.25;
constexpr double kWalkExposureS = 0.020;

// Length of the walking scenes' lap: 4 (side - 2 radius) + 2 pi radius = 5.171 m.
double walking_lap_length_m();

// The gait of a walking scene, or nothing for another name.
//
// "messor_tripod95" (messor2_1): tripod gait at 95 % of the top speed of
// 0.16 m/s, 0.152 m/s; 0.10 m steps (52 per lap, 0.0994 m) at 1.53 Hz;
// swing 75 % of a step (duty factor 0.625); bounce 5 mm, pitch 1.0 deg every
// step, roll 1.5 deg and yaw 0.8 deg every two steps; surge 15 %; shake 1.3
// deg at 7 Hz (a 3-D printed mast on a trunk carried by three servo legs).
// Gait blur over a lap: 5.5 px mean, 21 px at most, 8.4 px mean mid-swing,
// 3.6 px in the support phase (2.3 px on the straights, 6.4 px in the turns).
// "messor_tripod45" (messor2_2): the same gait at 45 %, 0.072 m/s: the same
// steps at 0.72 Hz, the same bounce, roll and pitch (they follow the legs'
// geometry), the shake 0.6 deg (it grows with the legs' swing speed).
// Gait blur 2.6 px mean, 10 px at most, 3.9 px mid-swing, 1.1 px in the
// support phase on the straights.
// "messor_crawl" (messor2_3): crawl gait, one leg at a time, 0.05 m/s;
// 0.02 m per leg step (258 per lap) at 2.49 Hz, swing 50 % of a step;
// bounce 1.5 mm every step, pitch 0.4 deg every 3 steps, roll 0.6 deg every
// 6 steps (one gait cycle), no yaw; surge 5 %; shake 0.12 deg at 7 Hz (five
// legs always carry the trunk). Gait blur 1.1 px mean, 3.5 px at most (in
// the turns), 0.5 px in the support phase on the straights.
std::optional<HexapodGait> walking_gait(const std::string& scene);

// The camera motion of a named scene as a smooth function of time (sums of
// sinusoids; laps and a gait for the walking scenes), deterministic from the
// seed.
//
// "desk": hand-held motion over the desk. The camera at (0, 0, 1.35) m looks
// down 27 deg at the desk centre; each position axis is the sum of two
// sinusoids (x: 10 cm at 0.13 Hz + 3 cm at 0.37 Hz; y: 6 cm at 0.11 Hz + 2 cm
// at 0.29 Hz; z: 4 cm at 0.17 Hz + 1.5 cm at 0.41 Hz), each rotation axis 2.5
// deg at 0.19 Hz + 1 deg at 0.53 Hz. The seed draws the phases and scales the
// frequencies by 0.9-1.1: speed <= 0.21 m/s, attitude <= 6.1 deg from the
// base (look-at) attitude, angular rate <= 12 deg/s.
//
// "rotation" (like TUM fr1_rpy): the camera at (0, 0, 1.3) m, looking along
// +y pitched down 10 deg, sweeps about its own axes one at a time: yaw (about
// camera y), then pitch (camera x), then roll (camera z), kRotationSweepS
// seconds each, repeating. A sweep goes 0 -> +30 deg -> -30 deg -> 0 with
// zero rate at both ends (three harmonics, so the rate is continuous); its
// peak rate is 45.7 deg/s. The seed picks each sweep's direction and a 0.2 deg
// hand tremor per axis at 1.1-1.5 Hz; translation is a 2 cm sinusoid per axis
// at 0.2-0.4 Hz. Bounds: attitude <= 30.4 deg from the base attitude, angular
// rate <= 50 deg/s, position within 4 cm of (0, 0, 1.3). One yaw-pitch-roll
// cycle takes 3 x 4.1 = 12.3 s (369 frames); 300 frames hold the yaw and
// pitch sweeps and most of the roll sweep.
//
// The walking scenes "messor_tripod95", "messor_tripod45", "messor_crawl"
// (see walking_gait and the kWalk constants): the trunk walks the lap at the
// gait's speed, heading along it; the seed picks the side of the square the
// walk starts on (in its middle), the gait phase at t = 0 and the shake of
// every step. A lap holds a whole number of gait cycles, so one lap period
// later the pose repeats exactly, except for the shake of the swing phase.
// Bounds over a lap (seeds 1-5; tripod 95 %, tripod 45 %, crawl): camera
// height 0.40 m +- the bounce (at most 0.6 mm lower where the trunk tilts);
// optical axis 20 deg down +- 2.0, 1.3, 0.5 deg; angular rate up to 138, 64,
// 20 deg/s, in the support phase 34, 16, 12 deg/s (the corners turn at 35,
// 16.5, 11.5 deg/s); the camera's speed peaks at 0.62, 0.29, 0.10 m/s (the
// swing's shake on the mast's lever).
class CameraPath {
 public:
  // Fails on an unknown scene name.
  static Result<CameraPath> make(const std::string& scene, uint64_t seed);
  // T_world_cam at t seconds after the first frame (any t, negative too).
  Pose pose_at(double t_s) const;
  const std::string& scene() const { return scene_; }
  // The pose the motion oscillates about (the look-at pose of "desk", the
  // sweeps' base of "rotation", the neutral posture at t = 0 of the walks).
  const Pose& base() const { return base_; }

  // The walking scenes' gait (nullptr for the others; its step_m is the one
  // that fits the lap), where in it the path is at t, the step frequency
  // (Hz) and the lap's period (s); zeros for the other scenes.
  const HexapodGait* gait() const { return walking_ ? &gait_ : nullptr; }
  GaitPhase gait_at(double t_s) const;
  double step_hz() const { return step_hz_; }
  double lap_period_s() const;

 private:
  struct Wave {
    double amplitude = 0.0;  // metres or radians
    double omega = 0.0;      // rad/s
    double phase = 0.0;      // rad
  };
  Pose walking_pose_at(double t_s) const;

  std::string scene_;
  Pose base_ = Pose::Identity();
  std::array<std::vector<Wave>, 3> position_waves_;  // world axes
  std::array<std::vector<Wave>, 3> rotation_waves_;  // camera axes (rotation vector)
  std::vector<double> sweep_signs_;                  // "rotation": one per sweep, cycled
  // The walking scenes.
  bool walking_ = false;
  HexapodGait gait_;
  double step_hz_ = 0.0;      // steps per second
  double start_s_m_ = 0.0;    // lap position (arc length) at t = 0
  double start_steps_ = 0.0;  // gait phase at t = 0, in steps
  uint64_t shake_seed_ = 0;   // the per-step shake
};

// Sweep duration of the "rotation" scene per axis, seconds.
constexpr double kRotationSweepS = 4.1;
// Sweep amplitude of the "rotation" scene, degrees.
constexpr double kRotationAmplitudeDeg = 30.0;

}  // namespace rgbd

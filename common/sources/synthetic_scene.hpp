#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "common/camera.hpp"
#include "common/result.hpp"
#include "common/types.hpp"

namespace rgbd {

// The synthetic RGB-D world: textured boxes (a room seen from inside, a desk,
// boxes, wall panels), a ray-casting renderer, camera paths, and the sensor
// effects (depth noise, motion blur). World frame of the standard room: x
// right, y forward (towards the desk), z up, metres, floor at z = 0.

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
};

// Procedural texture (CV_8UC3, BGR) of width x height texels: multi-octave
// colour noise under a dead-leaves layer of polygons, discs, rings and bars at
// sizes from min_feature to max_feature texels. Non-periodic, rich in corners
// and blobs at every scale; deterministic from seed.
cv::Mat make_procedural_texture(int width, int height, uint64_t seed, double min_feature = 4.0,
                                double max_feature = 80.0);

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

// Adds Gaussian depth noise with sigma(z) = sigma_at_1m * z^2 (metres) to a
// CV_16UC1 depth image in place; 0 pixels stay 0. Deterministic from seed.
void add_depth_noise(cv::Mat& depth, double depth_units_per_metre, double sigma_at_1m,
                     uint64_t seed);

// Dominant direction (unit, pixels) of the image motion between the previous
// and this frame, from the depth of this frame and the motion T_prev_cur.
// Returns (1, 0) when the image barely moves.
Eigen::Vector2d image_motion_direction(const CameraIntrinsics& camera, const cv::Mat& depth,
                                       double depth_units_per_metre, const Pose& T_prev_cur);

// Length (pixels) of the image motion T_prev_cur causes: the RMS of the flow
// over the same 16 x 12 grid of depth samples as image_motion_direction, in
// the pixels of camera (pass a low-resolution camera and depth to measure
// cheaply, then scale). 0 when no sample has depth.
double image_motion_length(const CameraIntrinsics& camera, const cv::Mat& depth,
                           double depth_units_per_metre, const Pose& T_prev_cur);

// What motion blur does to depth. kSmear: mixed depths where foreground and
// background meet, planar interiors keep their depth. kSmearAndDrop: as
// kSmear, but where the mixed depth differs from the pixel's own by more
// than 10 % the pixel has no measurement (a structured-light sensor loses
// its pattern where the blur mixes near and far surfaces): thin objects such
// as chair legs vanish and depth edges fray, as in the paper's Fig. 4d.
enum class DepthBlur { kSmear, kSmearAndDrop };

// Motion blur of length_px pixels along direction (colour, in place) and the
// matching effect on depth (see DepthBlur). length_px <= 0: no change.
void apply_motion_blur(cv::Mat& color, cv::Mat& depth, double length_px,
                       const Eigen::Vector2d& direction, DepthBlur depth_blur = DepthBlur::kSmear);

}  // namespace rgbd

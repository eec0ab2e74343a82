// The walking-robot scenes ("messor_*"): the hexapod's path and gait, the
// mockup lab, and the gait-driven motion blur (issue 9; the set-up of the
// PUT RGB-D SLAM paper's section 4).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "common/sharpness.hpp"
#include "common/sim/synthetic_source.hpp"
#include "tests/unit/common/sim/frame_suitability.hpp"

namespace rgbd {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
const std::vector<std::string> kWalks = {"messor_tripod95", "messor_tripod45", "messor_crawl"};

double nominal_speed(const std::string& scene) {
  if (scene == "messor_tripod95") return 0.95 * 0.16;
  if (scene == "messor_tripod45") return 0.45 * 0.16;
  return 0.05;
}

double rotation_angle(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle();
}

SyntheticSource::Options walk_options(const std::string& scene, size_t frames, uint64_t seed = 1) {
  SyntheticSource::Options options;
  options.scene = scene;
  options.frames = frames;
  options.seed = seed;
  return options;
}

// The camera's height range over one lap, sampled every dt.
struct HeightRange {
  double min_m = 1e9, max_m = -1e9;
};

HeightRange lap_heights(const CameraPath& path, double dt) {
  HeightRange out;
  for (double t = 0.0; t <= path.lap_period_s(); t += dt) {
    const double z = path.pose_at(t).translation().z();
    out.min_m = std::min(out.min_m, z);
    out.max_m = std::max(out.max_m, z);
  }
  return out;
}

// The robot's speed as the camera shows it: positions once per step, mid-way
// through the support phase (where the swing's shake has died down and the
// gait's sway is the same every time), so that only the walk remains.
double walking_speed(const CameraPath& path) {
  const double support_middle = 0.5 * (1.0 + path.gait()->swing_fraction);
  const double t0 = std::fmod(support_middle - path.gait_at(0.0).phase + 1.0, 1.0) / path.step_hz();
  const long steps = std::lround(path.step_hz() * path.lap_period_s());
  double length = 0.0;
  for (long k = 0; k < steps; ++k)
    length += (path.pose_at(t0 + (k + 1) / path.step_hz()).translation() -
               path.pose_at(t0 + k / path.step_hz()).translation())
                  .norm();
  return length / (steps / path.step_hz());
}

TEST(WalkingPath, SpeedMatchesTheGait) {
  for (const std::string& scene : kWalks) {
    for (uint64_t seed : {1u, 2u}) {
      auto path = CameraPath::make(scene, seed);
      ASSERT_TRUE(path.ok()) << path.error();
      ASSERT_NE(path->gait(), nullptr);
      EXPECT_NEAR(walking_speed(*path), nominal_speed(scene), 0.10 * nominal_speed(scene)) << scene;
      // Within 1 % in fact (the steps' chords cut the corners' arcs short).
      EXPECT_NEAR(walking_speed(*path), nominal_speed(scene), 0.01 * nominal_speed(scene)) << scene;
      EXPECT_NEAR(path->lap_period_s() * path->gait()->speed_mps, walking_lap_length_m(), 1e-9);
    }
  }
}

TEST(WalkingPath, StepFrequencyFollowsFromSpeedAndStep) {
  for (const std::string& scene : kWalks) {
    auto path = CameraPath::make(scene, 3);
    ASSERT_TRUE(path.ok());
    const HexapodGait& gait = *path->gait();
    EXPECT_NEAR(path->step_hz(), gait.speed_mps / gait.step_m, 1e-12);
    // Whole gait cycles per lap.
    const double steps_per_lap = path->step_hz() * path->lap_period_s();
    EXPECT_NEAR(steps_per_lap, std::round(steps_per_lap), 1e-9) << scene;
    const long cycle = std::lcm(gait.pitch_period_steps, gait.roll_period_steps);
    EXPECT_EQ(std::lround(steps_per_lap) % cycle, 0) << scene;
    // gait_at counts the steps: one lap later, the same phase, n steps on.
    const GaitPhase a = path->gait_at(1.234), b = path->gait_at(1.234 + path->lap_period_s());
    EXPECT_EQ(b.step - a.step, std::lround(steps_per_lap));
    EXPECT_NEAR(a.phase, b.phase, 1e-6);
  }
  auto tripod = CameraPath::make("messor_tripod95", 1);
  EXPECT_NEAR(tripod->step_hz(), 1.53, 0.01);
  EXPECT_NEAR(tripod->gait()->step_m, 0.10, 0.005);
}

TEST(WalkingPath, CameraHeightStaysWithinTheBounce) {
  for (const std::string& scene : kWalks) {
    for (uint64_t seed : {1u, 4u}) {
      auto path = CameraPath::make(scene, seed);
      ASSERT_TRUE(path.ok());
      const double bounce = path->gait()->bounce_m;
      // Finer than the frames, to catch the extremes.
      const HeightRange lap = lap_heights(*path, 1.0 / 300.0);
      // The trunk's tilt lowers the camera on its mast by 0.25 m (1 - cos
      // 5 deg) at most.
      constexpr double kTiltSag = 0.001;
      EXPECT_LE(lap.max_m, kWalkCameraHeightM + bounce + 1e-6) << scene;
      EXPECT_GE(lap.min_m, kWalkCameraHeightM - bounce - kTiltSag) << scene;
      EXPECT_GE(lap.max_m - lap.min_m, 1.8 * bounce) << scene << ": it bounces";
    }
  }
}

TEST(WalkingPath, LookAlongTheLapTiltedDown) {
  for (const std::string& scene : kWalks) {
    auto path = CameraPath::make(scene, 2);
    ASSERT_TRUE(path.ok());
    double max_tilt_error = 0.0, max_offset = 0.0, turned = 0.0;
    const auto heading = [](const Pose& pose) {
      const Eigen::Vector3d axis = pose.linear().col(2);  // optical axis in the world
      return std::atan2(axis.y(), axis.x());
    };
    double previous = heading(path->pose_at(0.0));
    for (double t = 0.0; t <= path->lap_period_s(); t += 0.1) {
      const Pose pose = path->pose_at(t);
      const double tilt = std::asin(-pose.linear().col(2).z()) / kDeg;
      max_tilt_error = std::max(max_tilt_error, std::fabs(tilt - kWalkTiltDeg));
      // On the 1.4 m square (the mast sways a few mm).
      max_offset = std::max(max_offset, pose.translation().head<2>().cwiseAbs().maxCoeff());
      const double now = heading(pose);
      turned += std::remainder(now - previous, 2.0 * kPi);
      previous = now;
    }
    EXPECT_LE(max_tilt_error, 5.0) << scene;  // 20 deg +- the gait's pitch and shake
    EXPECT_NEAR(max_offset, 0.5 * kWalkLapSideM, 0.02) << scene;
    EXPECT_NEAR(turned, 2.0 * kPi, 0.1) << scene << ": one counter-clockwise lap";
  }
}

TEST(WalkingPath, LapsClose) {
  for (const std::string& scene : kWalks) {
    for (uint64_t seed : {1u, 5u}) {
      auto path = CameraPath::make(scene, seed);
      ASSERT_TRUE(path.ok());
      const double period = path->lap_period_s();
      // Any moment: back within the reach of two swing-phase shakes (pitch,
      // roll, yaw at 1, 1, 0.7 of the amplitude, scaled by up to 1.3).
      const double shake = 2.0 * 1.3 * path->gait()->vibration_deg * std::sqrt(2.0 + 0.7 * 0.7);
      for (double t : {0.0, 3.3, 7.1}) {
        const Pose a = path->pose_at(t), b = path->pose_at(t + period);
        EXPECT_LE((a.translation() - b.translation()).norm(), kWalkMastM * shake * kDeg + 1e-6)
            << scene << " t " << t;
        EXPECT_LE(rotation_angle(a.linear().transpose() * b.linear()) / kDeg, shake + 1e-6)
            << scene;
      }
      // In the support phase (no shake) the lap repeats exactly.
      int checked = 0;
      for (double t = 0.0; checked < 5 && t < 20.0; t += 0.05) {
        if (path->gait_at(t).swing) continue;
        const Pose a = path->pose_at(t), b = path->pose_at(t + 2.0 * period);
        EXPECT_LE((a.translation() - b.translation()).norm(), 1e-6) << scene << " t " << t;
        EXPECT_LE(rotation_angle(a.linear().transpose() * b.linear()), 1e-6) << scene;
        ++checked;
      }
      EXPECT_EQ(checked, 5);
    }
  }
}

TEST(WalkingPath, ShakesOnlyInTheSwingPhase) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    auto path = CameraPath::make("messor_tripod95", seed);
    ASSERT_TRUE(path.ok());
    constexpr double kDt = 1.0 / 600.0;
    // Straight ahead first (the walk starts half-way along a side, 2.96 s
    // from the turn), then the whole lap with its corners.
    double swing_rate = 0.0, support_rate = 0.0, lap_support_rate = 0.0;
    for (double t = 0.0; t < path->lap_period_s(); t += kDt) {
      const double rate =
          rotation_angle(path->pose_at(t).linear().transpose() * path->pose_at(t + kDt).linear()) /
          kDt / kDeg;
      const bool swing = path->gait_at(t).swing;
      if (t < 2.8) {
        double& max_rate = swing ? swing_rate : support_rate;
        max_rate = std::max(max_rate, rate);
      }
      if (!swing) lap_support_rate = std::max(lap_support_rate, rate);
    }
    EXPECT_GE(swing_rate, 4.0 * support_rate) << "seed " << seed;
    EXPECT_LE(swing_rate, 150.0) << "seed " << seed;
    EXPECT_LE(support_rate, 20.0) << "seed " << seed;      // the gait's sway
    EXPECT_LE(lap_support_rate, 40.0) << "seed " << seed;  // and the corners' turn
  }
}

TEST(WalkingSource, KnowsTheScenesAndTheirLength) {
  const std::vector<std::string> names = SyntheticSource::scene_names();
  for (const std::string& scene : kWalks) {
    EXPECT_NE(std::find(names.begin(), names.end(), scene), names.end()) << scene;
    auto path = CameraPath::make(scene, 1);
    ASSERT_TRUE(path.ok());
    const double frames = SyntheticSource::default_frames(scene);
    EXPECT_NEAR(frames / kSyntheticRateHz, SyntheticSource::kWalkDefaultLaps * path->lap_period_s(),
                0.05);
  }
  EXPECT_EQ(SyntheticSource::default_frames("desk"), 300u);
  EXPECT_EQ(SyntheticSource::default_frames("messor_tripod95"), 3062u);
  EXPECT_EQ(CameraPath::make("desk", 1)->gait(), nullptr);
  EXPECT_EQ(CameraPath::make("desk", 1)->lap_period_s(), 0.0);
  auto unknown = CameraPath::make("messor_gallop", 1);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("messor_crawl"), std::string::npos) << unknown.error();
  auto bad = walk_options("messor_crawl", 10);
  bad.gait_blur = -1.0;
  EXPECT_FALSE(SyntheticSource::open(bad).ok());
  bad.gait_blur = std::nan("");
  EXPECT_FALSE(SyntheticSource::open(bad).ok());
}

TEST(WalkingSource, MockupTexturesStaySmall) {
  const SyntheticScene lab = SyntheticScene::make_mockup(1);
  EXPECT_GE(lab.boxes().size(), 30u);
  EXPECT_LT(lab.texture_bytes(), 12u * 1024 * 1024);
}

TEST(WalkingSource, SameSeedSameFramesOtherSeedOtherFrames) {
  auto options = walk_options("messor_tripod95", 20, 3);
  options.noise = 0.001;
  auto a = SyntheticSource::open(options);
  auto b = SyntheticSource::open(options);
  options.seed = 4;
  auto c = SyntheticSource::open(options);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  for (size_t index : {0u, 7u}) {
    auto fa = (*a)->render_frame(index), fb = (*b)->render_frame(index),
         fc = (*c)->render_frame(index);
    ASSERT_TRUE(fa.ok() && fb.ok() && fc.ok()) << fa.error();
    EXPECT_EQ(cv::norm(fa->color, fb->color, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(fa->depth, fb->depth, cv::NORM_INF), 0.0);
    EXPECT_GT(cv::norm(fa->color, fc->color, cv::NORM_L1), 0.0);
    EXPECT_EQ(*(*a)->blur_px(index), *(*b)->blur_px(index));
  }
  for (size_t i = 0; i < 20; ++i)
    EXPECT_TRUE((*a)->groundtruth()[i].T_world_cam.isApprox((*b)->groundtruth()[i].T_world_cam));
  EXPECT_FALSE((*a)->groundtruth()[5].T_world_cam.isApprox((*c)->groundtruth()[5].T_world_cam));
}

// The blur length over a lap, mid-swing (the shake's envelope above half)
// and in the support phase (probes only: cheap).
struct BlurStats {
  double mean = 0, max = 0, swing_mean = 0, support_mean = 0;
};

BlurStats lap_blur(const SyntheticSource& source) {
  BlurStats stats;
  int swing = 0, support = 0;
  const size_t frames = source.options().frames;
  for (size_t i = 0; i < frames; ++i) {
    auto length = source.blur_px(i);
    EXPECT_TRUE(length.ok());
    if (!length.ok()) return stats;
    stats.mean += *length;
    stats.max = std::max(stats.max, *length);
    const GaitPhase phase = source.path().gait_at(synthetic_time_s(i));
    if (phase.envelope >= 0.5) {
      stats.swing_mean += *length, ++swing;
    } else if (!phase.swing) {
      stats.support_mean += *length, ++support;
    }
  }
  stats.mean /= static_cast<double>(frames);
  stats.swing_mean /= std::max(1, swing);
  stats.support_mean /= std::max(1, support);
  return stats;
}

size_t lap_frames(const std::string& scene) {
  return static_cast<size_t>(std::lround(walking_lap_length_m() / nominal_speed(scene) * 30.0));
}

// The parameters of the three sequences and their blur over one lap; the
// table goes to stdout (the note's parameter table).
TEST(WalkingSource, BlurIsWorstInTheSwingOfTheFastTripod) {
  std::vector<BlurStats> blur;
  std::printf(
      "scene            gait    speed m/s  step Hz  bounce mm  pitch deg  roll deg  shake deg   "
      "blur px mean / max (mid-swing, support)\n");
  for (const std::string& scene : kWalks) {
    auto source = SyntheticSource::open(walk_options(scene, lap_frames(scene)));
    ASSERT_TRUE(source.ok()) << source.error();
    const CameraPath& path = (*source)->path();
    const HexapodGait& g = *path.gait();
    blur.push_back(lap_blur(**source));
    const BlurStats& b = blur.back();
    std::printf(
        "%-16s %-7s %.3f      %.2f     %.1f        %.1f        %.1f       %.2f @ %.0f Hz  %.1f / "
        "%.1f (%.1f, %.1f)\n",
        scene.c_str(), g.name.c_str(), walking_speed(path), path.step_hz(), 1000.0 * g.bounce_m,
        g.pitch_deg, g.roll_deg, g.vibration_deg, g.vibration_hz, b.mean, b.max, b.swing_mean,
        b.support_mean);
    EXPECT_GT(b.swing_mean, b.support_mean) << scene;
  }
  const BlurStats &fast = blur[0], &slow = blur[1], &crawl = blur[2];
  EXPECT_GE(fast.swing_mean, 2.0 * fast.support_mean);
  EXPECT_GE(fast.mean, 1.5 * slow.mean);
  EXPECT_GE(slow.mean, 1.5 * crawl.mean);
  EXPECT_GE(fast.max, 15.0);  // the paper's Fig. 4c: too blurred to track
  EXPECT_LE(fast.max, 30.0);
  EXPECT_LE(crawl.max, 4.0);  // the crawl avoids excessive blur
}

TEST(WalkingSource, GaitBlurScalesAndSwitchesOff) {
  auto options = walk_options("messor_tripod95", 30, 1);
  auto normal = SyntheticSource::open(options);
  options.gait_blur = 2.0;
  auto doubled = SyntheticSource::open(options);
  options.gait_blur = 0.0;
  auto off = SyntheticSource::open(options);
  options.blur = 4.0;
  auto fixed = SyntheticSource::open(options);
  ASSERT_TRUE(normal.ok() && doubled.ok() && off.ok() && fixed.ok());
  for (size_t i : {0u, 9u, 21u}) {
    EXPECT_NEAR(*(*doubled)->blur_px(i), 2.0 * *(*normal)->blur_px(i), 1e-9);
    EXPECT_GT(*(*normal)->blur_px(i), 0.0);
    EXPECT_EQ(*(*off)->blur_px(i), 0.0);
    EXPECT_EQ(*(*fixed)->blur_px(i), 4.0);
  }
  EXPECT_FALSE((*normal)->blur_px(30).ok());
  // Off: the frame is the plain rendering.
  auto plain = (*off)->scene().render((*off)->camera(), (*off)->groundtruth()[9].T_world_cam);
  auto frame = (*off)->render_frame(9);
  ASSERT_TRUE(plain.ok() && frame.ok());
  EXPECT_EQ(cv::norm(plain->color, frame->color, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(plain->depth, frame->depth, cv::NORM_INF), 0.0);
}

// Fig. 4 of the paper: a frame mid-swing is blurred, colour and depth, while
// the support-phase frames around it are sharp.
TEST(WalkingSource, SwingFrameIsBlurredSupportFrameIsSharp) {
  auto source = SyntheticSource::open(walk_options("messor_tripod95", 60, 1));
  ASSERT_TRUE(source.ok());
  size_t swing = 0, support = 0;
  double swing_blur = 0.0, support_blur = 1e9;
  for (size_t i = 0; i < 40; ++i) {
    const double length = *(*source)->blur_px(i);
    const GaitPhase phase = (*source)->path().gait_at(synthetic_time_s(i));
    if (phase.swing && length > swing_blur) swing = i, swing_blur = length;
    if (!phase.swing && length < support_blur) support = i, support_blur = length;
  }
  ASSERT_GE(swing_blur, 3.0 * support_blur);
  auto a = (*source)->render_frame(swing);
  auto b = (*source)->render_frame(support);
  ASSERT_TRUE(a.ok() && b.ok());
  const double sharp_swing = sharpness_score(a->color), sharp_support = sharpness_score(b->color);
  std::printf(
      "frame %zu (swing): blur %.1f px, sharpness %.0f; frame %zu (support): %.1f px, %.0f\n",
      swing, swing_blur, sharp_swing, support, support_blur, sharp_support);
  EXPECT_LT(sharp_swing, 0.5 * sharp_support);
  // Depth: the swing frame loses its edges (smeared and dropped).
  auto options = walk_options("messor_tripod95", 60, 1);
  options.gait_blur = 0.0;
  auto sharp = SyntheticSource::open(options);
  auto a_sharp = (*sharp)->render_frame(swing);
  ASSERT_TRUE(a_sharp.ok());
  const int lost = cv::countNonZero(a_sharp->depth) - cv::countNonZero(a->depth);
  EXPECT_GE(lost, 2000) << "blurred depth keeps its edges";
  EXPECT_LE(lost, 0.1 * a->depth.total());
  cv::Mat same;
  cv::compare(a->depth, a_sharp->depth, same, cv::CMP_EQ);
  EXPECT_GE(cv::countNonZero(same), 0.8 * same.total());  // planar interiors keep depth
}

// The mockup's views, sharp and blurred, still suit the front-end: ORB
// corners over the whole image and depth nearly everywhere, in range.
TEST(WalkingSource, FramesSuitVisualOdometry) {
  cv::Ptr<cv::ORB> orb = cv::ORB::create(500);
  for (const std::string& scene : kWalks) {
    auto options = walk_options(scene, 3000);
    options.gait_blur = 0.0;
    auto source = SyntheticSource::open(options);
    ASSERT_TRUE(source.ok());
    double render_ms = 0;
    int rendered = 0;
    // Along a side and through a corner.
    for (size_t index : {0u, 700u, 1500u, 2300u}) {
      const auto start = std::chrono::steady_clock::now();
      auto frame = (*source)->render_frame(index);
      render_ms +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      ++rendered;
      ASSERT_TRUE(frame.ok());
      test::expect_suits_visual_odometry(*orb, *frame, scene + " frame " + std::to_string(index),
                                         0.95, 0.4);
    }
    std::printf("%s: %.1f ms per 640x480 frame (no blur)\n", scene.c_str(), render_ms / rendered);
  }
}

TEST(ImageMotion, LengthIsTheFlowOfARotation) {
  const CameraIntrinsics camera = *camera_preset("synthetic");
  cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(2 * 5000));
  // A small pitch (about camera x) moves every pixel by ~fy * angle.
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(0.01, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_NEAR(image_motion_length(camera, depth, 5000.0, T), 525.0 * 0.01, 0.1 * 5.25);
  // A sideways shift of 1 cm at 2 m: fx * 0.01 / 2 everywhere.
  T = Pose::Identity();
  T.translation() = Eigen::Vector3d(0.01, 0, 0);
  EXPECT_NEAR(image_motion_length(camera, depth, 5000.0, T), 525.0 * 0.01 / 2.0, 1e-6);
  EXPECT_EQ(image_motion_length(camera, cv::Mat(480, 640, CV_16UC1, cv::Scalar(0)), 5000.0, T),
            0.0);
}

// Long blurs are filtered in pieces (OpenCV's DFT path is far slower): the
// result is still a box of the given length along the direction.
TEST(ImageMotion, LongBlurIsABoxAlongTheMotion) {
  for (double length : {6.0, 15.0, 31.0}) {
    cv::Mat color(60, 200, CV_8UC3, cv::Scalar::all(0));
    color(cv::Rect(100, 0, 100, 60)).setTo(cv::Scalar::all(240));
    cv::Mat depth;
    apply_motion_blur(color, depth, length, Eigen::Vector2d(1, 0));
    const int row = 30;
    for (int u = 0; u < 200; ++u) {
      // Pixel u averages [u - L/2, u + L/2]; the bright side starts at 99.5.
      const double lo = u - 0.5 * length, hi = u + 0.5 * length;
      const double expected = 240.0 * std::clamp((hi - 99.5) / (hi - lo), 0.0, 1.0);
      EXPECT_NEAR(color.at<cv::Vec3b>(row, u)[1], expected, 240.0 / length + 2.0)
          << "length " << length << " u " << u;
    }
  }
}

TEST(ImageMotion, DropModeLosesThinObjectsAndSmearModeKeepsThem) {
  // A 6 px wide post at 1.5 m in front of a wall at 3 m, blurred sideways 12 px.
  cv::Mat depth(40, 120, CV_16UC1, cv::Scalar(3 * 5000));
  depth(cv::Rect(57, 0, 6, 40)).setTo(cv::Scalar(1.5 * 5000));
  cv::Mat color(40, 120, CV_8UC3, cv::Scalar::all(100));
  cv::Mat smear = depth.clone(), drop = depth.clone(), c1 = color.clone(), c2 = color.clone();
  apply_motion_blur(c1, smear, 12.0, Eigen::Vector2d(1, 0), DepthBlur::kSmear);
  apply_motion_blur(c2, drop, 12.0, Eigen::Vector2d(1, 0), DepthBlur::kSmearAndDrop);
  EXPECT_EQ(cv::norm(c1, c2, cv::NORM_INF), 0.0);  // colour alike
  for (int u = 57; u < 63; ++u) {
    EXPECT_GT(smear.at<uint16_t>(20, u), 1.5 * 5000) << u;  // mixed, not lost
    EXPECT_EQ(drop.at<uint16_t>(20, u), 0) << u;            // the post vanishes
  }
  // Far from the post both keep the wall's exact depth.
  EXPECT_EQ(drop.at<uint16_t>(20, 10), 3 * 5000);
  EXPECT_EQ(smear.at<uint16_t>(20, 110), 3 * 5000);
}

}  // namespace
}  // namespace rgbd

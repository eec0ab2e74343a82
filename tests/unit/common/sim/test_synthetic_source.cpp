#include "common/sim/synthetic_source.hpp"
#include "tests/unit/common/sim/frame_suitability.hpp"

#include <chrono>
#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

namespace rgbd {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

SyntheticSource::Options options_for(const std::string& scene, size_t frames, uint64_t seed = 1) {
  SyntheticSource::Options options;
  options.scene = scene;
  options.frames = frames;
  options.seed = seed;
  return options;
}

double rotation_angle(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle();
}

TEST(SyntheticSource, RejectsUnknownSceneAndBadValues) {
  auto unknown = SyntheticSource::open(options_for("kitchen", 10));
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.error().find("kitchen"), std::string::npos);
  EXPECT_FALSE(SyntheticSource::open(options_for("desk", 0)).ok());
  auto noisy = options_for("desk", 10);
  noisy.noise = -0.001;
  EXPECT_FALSE(SyntheticSource::open(noisy).ok());
  noisy.noise = std::nan("");
  EXPECT_FALSE(SyntheticSource::open(noisy).ok());
  auto blurred = options_for("desk", 10);
  blurred.blur = 1000;
  EXPECT_FALSE(SyntheticSource::open(blurred).ok());
  auto preset = options_for("desk", 10);
  preset.camera_preset = "nonesuch";
  EXPECT_FALSE(SyntheticSource::open(preset).ok());
  EXPECT_EQ(SyntheticSource::scene_names(),
            (std::vector<std::string>{"desk", "rotation", "messor_tripod95", "messor_tripod45",
                                      "messor_crawl"}));
}

TEST(SyntheticSource, StreamsFramesAt30HzThenEnds) {
  auto source = SyntheticSource::open(options_for("desk", 3));
  ASSERT_TRUE(source.ok()) << source.error();
  EXPECT_EQ((*source)->size_hint(), 3u);
  const Trajectory& gt = (*source)->groundtruth();
  ASSERT_EQ(gt.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    SourceItem item = (*source)->next();
    ASSERT_EQ(item.kind, SourceItem::Kind::kFrame) << item.error;
    EXPECT_EQ(item.frame.sequence, i);
    EXPECT_EQ(item.frame.stamp_ns, gt[i].stamp_ns);
    EXPECT_EQ(item.frame.depth_stamp_ns, item.frame.stamp_ns);
    EXPECT_EQ(item.frame.stamp_ns % 1000, 0);  // whole microseconds, exact in TUM text
    EXPECT_EQ(item.frame.color.type(), CV_8UC3);
    EXPECT_EQ(item.frame.depth.type(), CV_16UC1);
    EXPECT_EQ(item.frame.color.size(), cv::Size(640, 480));
    if (i > 0) {
      EXPECT_NEAR(gt[i].stamp_ns - gt[i - 1].stamp_ns, 33'333'333, 1000);
    }
  }
  EXPECT_EQ((*source)->next().kind, SourceItem::Kind::kEnd);
}

TEST(SyntheticSource, SameSeedSameFramesOtherSeedOtherFrames) {
  auto options = options_for("desk", 10, 3);
  options.noise = 0.001;
  options.blur = 3;
  auto a = SyntheticSource::open(options);
  auto b = SyntheticSource::open(options);
  options.seed = 4;
  auto c = SyntheticSource::open(options);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  for (size_t index : {0u, 7u}) {
    auto fa = (*a)->render_frame(index), fb = (*b)->render_frame(index),
         fc = (*c)->render_frame(index);
    ASSERT_TRUE(fa.ok() && fb.ok() && fc.ok());
    EXPECT_EQ(cv::norm(fa->color, fb->color, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(fa->depth, fb->depth, cv::NORM_INF), 0.0);
    EXPECT_GT(cv::norm(fa->color, fc->color, cv::NORM_L1), 0.0);
    EXPECT_GT(cv::norm(fa->depth, fc->depth, cv::NORM_L1), 0.0);
  }
  EXPECT_FALSE((*a)->groundtruth()[5].T_world_cam.isApprox((*c)->groundtruth()[5].T_world_cam));
}

TEST(CameraPath, RotationSweepsStayWithinTheirStatedBounds) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    auto path = CameraPath::make("rotation", seed);
    ASSERT_TRUE(path.ok());
    const Pose& base = path->base();
    Eigen::Vector3d max_axis_deg = Eigen::Vector3d::Zero();
    double max_angle = 0, max_rate = 0, max_offset = 0;
    constexpr double kDt = 1.0 / 300.0;  // finer than the frames, to catch peaks
    Pose previous = path->pose_at(0.0);
    for (double t = kDt; t < 3 * 3 * kRotationSweepS; t += kDt) {
      const Pose pose = path->pose_at(t);
      const Eigen::Matrix3d R_base_cam = base.linear().transpose() * pose.linear();
      max_angle = std::max(max_angle, rotation_angle(R_base_cam));
      const Eigen::AngleAxisd aa(R_base_cam);
      max_axis_deg = max_axis_deg.cwiseMax((aa.axis() * aa.angle()).cwiseAbs() / kDeg);
      max_rate =
          std::max(max_rate, rotation_angle(previous.linear().transpose() * pose.linear()) / kDt);
      max_offset = std::max(max_offset, (pose.translation() - base.translation()).norm());
      previous = pose;
    }
    EXPECT_LE(max_angle / kDeg, 30.4) << "seed " << seed;
    EXPECT_LE(max_rate / kDeg, 50.0) << "seed " << seed;
    EXPECT_GE(max_rate / kDeg, 40.0) << "seed " << seed;  // it really sweeps fast
    for (int axis = 0; axis < 3; ++axis)
      EXPECT_GE(max_axis_deg[axis], 29.0) << "seed " << seed << " axis " << axis;
    EXPECT_LE(max_offset, 0.04) << "seed " << seed;
  }
}

TEST(CameraPath, DeskMotionIsGentle) {
  auto path = CameraPath::make("desk", 5);
  ASSERT_TRUE(path.ok());
  constexpr double kDt = 1.0 / 30.0;
  double max_speed = 0, max_angle = 0, max_rate = 0;
  Pose previous = path->pose_at(0.0);
  for (double t = kDt; t < 60.0; t += kDt) {
    const Pose pose = path->pose_at(t);
    max_speed = std::max(max_speed, (pose.translation() - previous.translation()).norm() / kDt);
    max_rate =
        std::max(max_rate, rotation_angle(previous.linear().transpose() * pose.linear()) / kDt);
    max_angle =
        std::max(max_angle, rotation_angle(path->base().linear().transpose() * pose.linear()));
    previous = pose;
  }
  EXPECT_LE(max_speed, 0.25);
  EXPECT_GE(max_speed, 0.08);
  EXPECT_LE(max_angle / kDeg, 6.1);
  EXPECT_LE(max_rate / kDeg, 12.0);
  EXPECT_FALSE(CameraPath::make("nonesuch", 1).ok());
}

// ORB as the front-end runs it must find plenty of well-spread corners, and
// depth must be valid almost everywhere, at 0.5-4.5 m like a Kinect's range.
TEST(SyntheticSource, FramesSuitVisualOdometry) {
  cv::Ptr<cv::ORB> orb = cv::ORB::create(500);
  for (const std::string scene : {"desk", "rotation"}) {
    auto source = SyntheticSource::open(options_for(scene, 370));
    ASSERT_TRUE(source.ok());
    double render_ms = 0;
    int rendered = 0;
    for (size_t index = 0; index < 370; index += 41) {
      const auto start = std::chrono::steady_clock::now();
      auto frame = (*source)->render_frame(index);
      render_ms +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      ++rendered;
      ASSERT_TRUE(frame.ok());
      test::expect_suits_visual_odometry(*orb, *frame, scene + " frame " + std::to_string(index),
                                         0.9, 0.5);
    }
    std::cout << scene << ": " << render_ms / rendered << " ms per 640x480 frame\n";
  }
}

TEST(SyntheticSource, NoiseMatchesSigmaTimesZSquared) {
  auto clean_options = options_for("rotation", 10, 2);
  auto noisy_options = clean_options;
  noisy_options.noise = 0.002;
  auto clean = SyntheticSource::open(clean_options);
  auto noisy = SyntheticSource::open(noisy_options);
  ASSERT_TRUE(clean.ok() && noisy.ok());
  auto a = (*clean)->render_frame(4);
  auto b = (*noisy)->render_frame(4);
  ASSERT_TRUE(a.ok() && b.ok());
  double sum_ratio2 = 0;
  int n = 0;
  for (int v = 0; v < a->depth.rows; ++v)
    for (int u = 0; u < a->depth.cols; ++u) {
      const int raw = a->depth.at<uint16_t>(v, u);
      if (raw == 0) continue;
      const double z = raw / 5000.0;
      const double e = (b->depth.at<uint16_t>(v, u) - raw) / 5000.0;
      const double normalised = e / (0.002 * z * z);
      sum_ratio2 += normalised * normalised;
      ++n;
    }
  ASSERT_GT(n, 100000);
  EXPECT_NEAR(std::sqrt(sum_ratio2 / n), 1.0, 0.05);
}

TEST(SyntheticSource, BlurSoftensColourAndKeepsPlanarDepth) {
  auto sharp_options = options_for("desk", 10, 1);
  auto blurred_options = sharp_options;
  blurred_options.blur = 8;
  auto sharp = SyntheticSource::open(sharp_options);
  auto blurred = SyntheticSource::open(blurred_options);
  ASSERT_TRUE(sharp.ok() && blurred.ok());
  auto a = (*sharp)->render_frame(5);
  auto b = (*blurred)->render_frame(5);
  ASSERT_TRUE(a.ok() && b.ok());
  const auto sharpness = [](const cv::Mat& color) {
    cv::Mat gray, lap;
    cv::cvtColor(color, gray, cv::COLOR_BGR2GRAY);
    cv::Laplacian(gray, lap, CV_32F);
    cv::Scalar mean, stddev;
    cv::meanStdDev(lap, mean, stddev);
    return stddev[0];
  };
  EXPECT_LT(sharpness(b->color), 0.7 * sharpness(a->color));
  cv::Mat same;
  cv::compare(a->depth, b->depth, same, cv::CMP_EQ);
  EXPECT_GE(cv::countNonZero(same), 0.85 * same.total());
  EXPECT_LT(cv::countNonZero(same), same.total());  // edges are smeared
}

}  // namespace
}  // namespace rgbd

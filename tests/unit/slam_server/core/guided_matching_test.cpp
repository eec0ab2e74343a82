#include "slam_server/core/feature_map.hpp"

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "common/sim/synthetic_source.hpp"

namespace rgbd::slam {
namespace {

// ORB keypoints of a frame with their 3-D points (synthetic camera: no distortion).
FrameKeypoints detect(const RgbdFrame& frame, const CameraIntrinsics& camera,
                      std::vector<cv::KeyPoint>* keypoints) {
  cv::Mat gray;
  cv::cvtColor(frame.color, gray, cv::COLOR_BGR2GRAY);
  FrameKeypoints out;
  cv::ORB::create(1000)->detectAndCompute(gray, cv::noArray(), *keypoints, out.descriptors);
  for (const cv::KeyPoint& k : *keypoints) {
    out.px_undistorted.push_back(k.pt);
    out.octave.push_back(k.octave);
    const uint16_t raw = frame.depth.at<uint16_t>(cvRound(k.pt.y), cvRound(k.pt.x));
    const double z = raw / frame.depth_units_per_metre;
    out.has_depth.push_back(raw > 0);
    out.p_cam.push_back(camera.backproject(k.pt.x, k.pt.y, z));
  }
  return out;
}

TEST(GuidedMatching, FindsMapFeaturesAgainOnTheSyntheticScene) {
  SyntheticSource::Options options;
  options.scene = "desk";
  options.frames = 30;
  options.seed = 3;
  auto source = SyntheticSource::open(options);
  ASSERT_TRUE(source.ok()) << source.error();
  const CameraIntrinsics& camera = (*source)->camera();
  const Trajectory& truth = (*source)->groundtruth();

  auto first = (*source)->render_frame(0);
  auto later = (*source)->render_frame(12);
  ASSERT_TRUE(first.ok() && later.ok());

  FeatureMap map;
  std::vector<cv::KeyPoint> kp0;
  const FrameKeypoints f0 = detect(*first, camera, &kp0);
  for (size_t i = 0; i < kp0.size(); ++i)
    if (f0.has_depth[i])
      map.add(0, truth[0].T_world_cam * f0.p_cam[i], f0.descriptors.row(i), f0.octave[i]);
  ASSERT_GT(map.size(), 300u);

  std::vector<cv::KeyPoint> kp1;
  const FrameKeypoints f1 = detect(*later, camera, &kp1);
  // A VO guess that is a little off, as a real one is.
  Pose guess = truth[12].T_world_cam;
  guess.translation() += Eigen::Vector3d(0.01, -0.005, 0.008);
  guess.linear() =
      guess.linear() * Eigen::AngleAxisd(0.008, Eigen::Vector3d::UnitY()).toRotationMatrix();

  const auto matches = map.match_guided(guess, camera, f1, {}, GuidedMatchingConfig{});
  int correct = 0;
  for (const GuidedMatch& m : matches) {
    const Eigen::Vector3d p_world = truth[12].T_world_cam * f1.p_cam[m.keypoint];
    if ((p_world - map.find(m.feature)->p_world).norm() < 0.015) ++correct;
  }
  EXPECT_GE(matches.size(), 150u);
  EXPECT_GE(correct, static_cast<int>(0.95 * matches.size()))
      << correct << " of " << matches.size() << " matches correct";

  // Features the caller tracks already are not searched again.
  std::unordered_set<FeatureId> all;
  for (FeatureId id = 0; id < map.size(); ++id) all.insert(id);
  EXPECT_TRUE(map.match_guided(guess, camera, f1, all, GuidedMatchingConfig{}).empty());
}

}  // namespace
}  // namespace rgbd::slam

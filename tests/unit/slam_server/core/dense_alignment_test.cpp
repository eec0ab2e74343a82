// Dense alignment on rendered frames of the synthetic desk scene (the true
// relative pose is known) and on a real fr1 frame against itself.
#include "slam_server/core/dense_alignment.hpp"

#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "common/sources/tum_folder_source.hpp"
#include "slam_server/core/frame_result.hpp"
#include "tests/unit/slam_server/core/desk_frames.hpp"

namespace rgbd::slam {
namespace {

cv::Mat gray_of(const RgbdFrame& frame) {
  cv::Mat gray;
  cv::cvtColor(frame.color, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

Pose perturbation(double mm, double deg) {
  Pose T = Pose::Identity();
  T.translation() = Eigen::Vector3d(1, -1, 0.5).normalized() * mm * 1e-3;
  T.linear() =
      Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d(0.3, 1, -0.2).normalized()).matrix();
  return T;
}

TEST(DenseAlignment, RecoversTheMotionBetweenTwoFramesOfTheDeskScene) {
  std::string why;
  const testing::DeskFrames desk = testing::desk_frames(0, 3, &why);
  ASSERT_TRUE(desk.source) << why;
  const RgbdFrame* first = &desk.first;
  const RgbdFrame* second = &desk.second;
  const Pose T_second_first = desk.T_world_second.inverse() * desk.T_world_first;
  ASSERT_GT(T_second_first.translation().norm(), 0.005);

  DenseAlignmentConfig config;
  config.max_correction_m = 0.1;
  config.max_correction_deg = 10;
  const DenseAligner aligner(config, desk.source->camera());
  const DenseReference reference = aligner.reference(aligner.prepare(
      gray_of(*first), first->depth, first->depth_units_per_metre, Pose::Identity()));
  ASSERT_GT(reference.levels.front().size(), 1000u);
  const DenseFrame current = aligner.prepare(gray_of(*second), second->depth,
                                             second->depth_units_per_metre, Pose::Identity());
  // From no motion at all: the alignment finds the whole motion.
  auto aligned = aligner.align(reference, current, Pose::Identity());
  ASSERT_TRUE(aligned.ok()) << aligned.error();
  const Pose error = T_second_first.inverse() * aligned->T_cur_ref;
  std::printf(
      "dense on the desk scene: %.3f mm, %.4f deg from the truth (motion %.1f mm, %.2f deg)\n",
      error.translation().norm() * 1e3, rotation_deg(error),
      T_second_first.translation().norm() * 1e3, rotation_deg(T_second_first));
  // Exact images: the error is far below the motion (measured 0.008 mm,
  // 0.0004 deg; a depth edge let in once made it 0.8 mm, 0.05 deg).
  EXPECT_LT(error.translation().norm(), 0.0001);
  EXPECT_LT(rotation_deg(error), 0.005);
  EXPECT_GT(aligned->points, 1000);

  // A guess too far from where the alignment ends is refused, with why.
  DenseAlignmentConfig strict = config;
  strict.max_correction_m = 0.001;
  const DenseAligner tight(strict, desk.source->camera());
  auto refused = tight.align(reference, current, Pose::Identity());
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("from the feature pose"), std::string::npos) << refused.error();
}

TEST(DenseAlignment, ARealFr1FrameAlignsToItselfFromAPerturbedGuess) {
  const std::filesystem::path folder =
      std::filesystem::path(RGBD_SOURCE_DIR) / "../shared/data/rgbd_dataset_freiburg1_xyz";
  if (!std::filesystem::exists(folder)) GTEST_SKIP() << "no fr1 window at " << folder;
  auto source = TumFolderSource::open(folder.string());
  ASSERT_TRUE(source.ok()) << source.error();
  const SourceItem item = (*source)->next();
  ASSERT_EQ(item.kind, SourceItem::Kind::kFrame);
  const RgbdFrame& frame = item.frame;

  const DenseAligner aligner(DenseAlignmentConfig{}, (*source)->camera());
  const DenseFrame prepared =
      aligner.prepare(gray_of(frame), frame.depth, frame.depth_units_per_metre, Pose::Identity());
  const DenseReference reference = aligner.reference(prepared);
  auto aligned = aligner.align(reference, prepared, perturbation(15, 1.0));
  ASSERT_TRUE(aligned.ok()) << aligned.error();
  EXPECT_LT(aligned->T_cur_ref.translation().norm(), 0.0005);
  EXPECT_LT(rotation_deg(aligned->T_cur_ref), 0.02);
  // The information is that of a well-constrained pose: positive definite.
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix6d>(aligned->information).eigenvalues().minCoeff(),
            0.0);
}

}  // namespace
}  // namespace rgbd::slam

// The tracker on two frames of the synthetic desk scene: ORB seeds the
// tracks, Lucas-Kanade moves them, RANSAC gives the motion.
#include "slam_server/core/tracker.hpp"

#include <algorithm>

#include <gtest/gtest.h>

#include "slam_server/core/frame_result.hpp"
#include "tests/unit/slam_server/core/desk_frames.hpp"

namespace rgbd::slam {
namespace {

TEST(Tracker, EstimatesTheMotionBetweenTwoFramesOfTheDeskScene) {
  std::string why;
  const testing::DeskFrames desk = testing::desk_frames(0, 3, &why);
  ASSERT_TRUE(desk.source) << why;
  const RgbdFrame* first = &desk.first;
  const RgbdFrame* second = &desk.second;

  StageTimings timings;
  Tracker tracker(Tracker::Config{}, desk.source->camera(), timings);
  Tracks tracks;
  PreparedFrame prepared = tracker.prepare(*first);
  const FrameKeypointSet keypoints = tracker.detect(*first, prepared, tracks);
  EXPECT_GT(keypoints.keypoints.size(), 500u);
  add_vo_tracks(keypoints, tracker.depth(prepared), 400, tracks);
  ASSERT_EQ(tracks.size(), 400u);
  // Keypoints on the tracks just made are no longer free.
  const FrameKeypointSet again = tracker.detect(*first, prepared, tracks);
  const auto free = std::count(again.free.begin(), again.free.end(), true);
  EXPECT_LE(free, static_cast<long>(again.keypoints.size()) - 400);
  tracker.end_frame(std::move(prepared), first->stamp_ns, Pose::Identity());

  const PreparedFrame next = tracker.prepare(*second);
  std::mt19937 rng(42);
  const VoEstimate vo = tracker.track(*second, next, tracks, rng);
  ASSERT_TRUE(vo.ok) << vo.failure;
  EXPECT_GT(vo.tracks, 300);
  EXPECT_GT(vo.inliers, 200);
  // Outliers of the consensus are dropped; every survivor has both depths.
  EXPECT_LE(tracks.size(), static_cast<size_t>(vo.tracks));
  const Pose expected = desk.T_world_first.inverse() * desk.T_world_second;
  const Pose error = expected.inverse() * vo.T_previous_current;
  EXPECT_LT(error.translation().norm(), 0.005);
  EXPECT_LT(rotation_deg(error), 0.3);

  // A frame without texture: nothing to track, the failure says so.
  RgbdFrame blank = *second;
  blank.color.setTo(cv::Scalar(128, 128, 128));
  const PreparedFrame flat = tracker.prepare(blank);
  Tracks none;
  const VoEstimate failed = tracker.track(blank, flat, none, rng);
  EXPECT_FALSE(failed.ok);
  EXPECT_EQ(failed.failure.rfind("vo:", 0), 0u) << failed.failure;
}

}  // namespace
}  // namespace rgbd::slam

// Keyframes on revisits, and relocalization against the whole map: a camera
// that stands still or comes back adds no keyframes, and a camera that jumps
// (a looping replay, a kidnapped robot) is found again without a pose guess.
#include <vector>

#include <gtest/gtest.h>

#include "common/sim/synthetic_source.hpp"
#include "slam_server/core/slam_pipeline.hpp"

namespace rgbd::slam {
namespace {

constexpr int64_t kFramePeriodNs = 33'333'333;

struct Sequence {
  CameraIntrinsics camera;
  std::vector<RgbdFrame> frames;
  Trajectory groundtruth;
};

Sequence desk(size_t frames) {
  SyntheticSource::Options options;
  options.scene = "desk";
  options.frames = frames;
  options.seed = 3;
  auto source = SyntheticSource::open(options);
  EXPECT_TRUE(source.ok()) << source.error();
  Sequence s;
  if (!source.ok()) return s;
  s.camera = (*source)->camera();
  s.groundtruth = (*source)->groundtruth();
  for (;;) {
    SourceItem item = (*source)->next();
    if (item.kind != SourceItem::Kind::kFrame) break;
    s.frames.push_back(std::move(item.frame));
  }
  return s;
}

SlamConfig deterministic_config() {
  SlamConfig config;
  config.backend.threaded = false;
  config.frontend.loop_closure.threaded = false;
  return config;
}

// Feeds `frame` as the next frame of the stream (sequence and time go on).
FrameResult feed(SlamPipeline& pipeline, const RgbdFrame& frame, uint64_t index) {
  RgbdFrame f = frame;
  f.sequence = index;
  f.stamp_ns = static_cast<int64_t>(index) * kFramePeriodNs;
  f.depth_stamp_ns = f.stamp_ns;
  return pipeline.process(f);
}

double position_error_m(const Pose& estimate, const Pose& truth) {
  return (estimate.translation() - truth.translation()).norm();
}

TEST(Revisit, ACameraStandingStillAddsNoKeyframes) {
  const Sequence s = desk(1);
  ASSERT_EQ(s.frames.size(), 1u);
  for (const bool reuse : {true, false}) {
    SlamConfig config = deterministic_config();
    config.frontend.keyframes.reuse_on_revisit = reuse;
    SlamPipeline pipeline(config, s.camera);
    for (uint64_t i = 0; i < 100; ++i) feed(pipeline, s.frames[0], i);
    ASSERT_TRUE(pipeline.finish().ok());
    const PipelineCounters& c = pipeline.counters();
    EXPECT_EQ(c.lost, 0u);
    if (reuse) {
      // max_frames_between asks for one every 15 frames; each finds the first.
      EXPECT_EQ(c.keyframes, 1u);
      EXPECT_GE(c.revisits, 6u);
    } else {
      EXPECT_GE(c.keyframes, 7u) << "without reuse the map grows with time";
      EXPECT_EQ(c.revisits, 0u);
    }
  }
}

constexpr size_t kPass = 120;  // about half a period of the desk path's slowest wave

// How far the camera jumps when frame 0 follows the last frame of a pass.
double jump_m(const Sequence& s) {
  return position_error_m(s.groundtruth[kPass - 1].T_world_cam, s.groundtruth[0].T_world_cam);
}

// One pass, then a kidnapping: two blank frames (tracking is lost) and the
// camera is back at the start, too far from where it was lost for guided
// matching around the last pose. Returns the results of the second pass.
std::vector<FrameResult> kidnap(SlamPipeline& pipeline, const Sequence& s, size_t second_pass) {
  uint64_t index = 0;
  for (size_t i = 0; i < kPass; ++i) feed(pipeline, s.frames[i], index++);
  // New buffers: assigning to the copy's Mat headers would blank frame 0 too.
  RgbdFrame blank = s.frames[0];
  blank.color = cv::Mat(blank.color.size(), blank.color.type(), cv::Scalar::all(0));
  blank.depth = cv::Mat(blank.depth.size(), blank.depth.type(), cv::Scalar::all(0));
  for (int i = 0; i < 2; ++i)
    EXPECT_EQ(feed(pipeline, blank, index++).status, TrackingStatus::kLost);
  std::vector<FrameResult> after;
  for (size_t i = 0; i < second_pass; ++i) after.push_back(feed(pipeline, s.frames[i], index++));
  EXPECT_TRUE(pipeline.finish().ok());
  return after;
}

// Worst position error of the second pass against the ground truth (the same
// world frame: the first frame is the origin of both).
double worst_error_on_second_pass(const SlamPipeline& pipeline, const Sequence& s, size_t frames) {
  const Trajectory estimate = pipeline.trajectory();
  EXPECT_EQ(estimate.size(), kPass + 2 + frames);
  if (estimate.size() != kPass + 2 + frames) return 1e9;
  const Pose T_gt0_inv = s.groundtruth.front().T_world_cam.inverse();
  double worst = 0.0;
  for (size_t i = 0; i < frames; ++i) {
    const Pose truth = T_gt0_inv * s.groundtruth[i].T_world_cam;
    worst = std::max(worst, position_error_m(estimate[kPass + 2 + i].T_world_cam, truth));
  }
  return worst;
}

TEST(Revisit, AKidnappedCameraIsRelocalizedAndAddsNoKeyframes) {
  const Sequence s = desk(kPass);
  ASSERT_EQ(s.frames.size(), kPass);
  ASSERT_GT(jump_m(s), 0.15);
  SlamPipeline pipeline(deterministic_config(), s.camera);
  const std::vector<FrameResult> after = kidnap(pipeline, s, 40);
  const PipelineCounters& c = pipeline.counters();

  EXPECT_TRUE(after[0].relocalized) << after[0].failure;
  EXPECT_EQ(after[0].status, TrackingStatus::kMapOnly);
  EXPECT_EQ(c.relocalizations, 1u);
  EXPECT_EQ(c.lost, 2u) << "the blank frames only";
  for (size_t i = 1; i < after.size(); ++i)
    EXPECT_EQ(after[i].status, TrackingStatus::kTracking) << "frame " << i << " after the jump";
  // The second pass is where the first was.
  EXPECT_LT(worst_error_on_second_pass(pipeline, s, after.size()), 0.01);
  // Nothing new was seen, so nothing new was added.
  uint64_t new_keyframes = 0, revisits = 0;
  for (const FrameResult& r : after) {
    new_keyframes += r.is_keyframe ? 1 : 0;
    revisits += r.revisit ? 1 : 0;
  }
  EXPECT_EQ(new_keyframes, 0u);
  EXPECT_GE(revisits, 1u);
}

// The same without relocalization: the first frame back is lost, and what
// follows starts a second map from the wrong pose.
TEST(Revisit, WithoutRelocalizationAKidnappedCameraGoesWrong) {
  const Sequence s = desk(kPass);
  ASSERT_GT(jump_m(s), 0.15);
  SlamConfig config = deterministic_config();
  config.frontend.relocalization.enabled = false;
  SlamPipeline pipeline(config, s.camera);
  const std::vector<FrameResult> after = kidnap(pipeline, s, 40);
  EXPECT_FALSE(after[0].relocalized);
  EXPECT_EQ(after[0].status, TrackingStatus::kLost);
  EXPECT_EQ(pipeline.counters().relocalizations, 0u);
  EXPECT_GT(worst_error_on_second_pass(pipeline, s, 40), 0.05);
}

}  // namespace
}  // namespace rgbd::slam

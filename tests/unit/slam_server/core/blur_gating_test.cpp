// The blur gate on the walking robot's tripod gait (messor_tripod95, the
// analogue of the paper's messor2_1): frames blurred in the swing phase are
// tracked but never become keyframes; the sharp support-phase frames do.
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "common/sim/synthetic_source.hpp"
#include "slam_server/core/slam_pipeline.hpp"

namespace rgbd::slam {
namespace {

struct WalkingFrames {
  CameraIntrinsics camera;
  std::vector<RgbdFrame> frames;
  std::vector<double> blur_px;  // the renderer's blur length per frame
};

// The first frames of the tripod gait at 95 % speed (120: 4 s, 6 steps).
WalkingFrames tripod95(size_t frames) {
  WalkingFrames w;
  SyntheticSource::Options options;
  options.scene = "messor_tripod95";
  options.frames = frames;
  options.seed = 7;
  options.noise = 0.002;
  auto source = SyntheticSource::open(options);
  EXPECT_TRUE(source.ok()) << source.error();
  if (!source.ok()) return w;
  w.camera = (*source)->camera();
  for (size_t i = 0; i < options.frames; ++i) {
    auto blur = (*source)->blur_px(i);
    SourceItem item = (*source)->next();
    EXPECT_TRUE(blur.ok() && item.kind == SourceItem::Kind::kFrame);
    if (!blur.ok() || item.kind != SourceItem::Kind::kFrame) break;
    w.blur_px.push_back(*blur);
    w.frames.push_back(std::move(item.frame));
  }
  return w;
}

std::vector<FrameResult> run(const WalkingFrames& w, bool gating) {
  SlamConfig config;
  config.backend.threaded = false;
  config.frontend.loop_closure.threaded = false;
  config.frontend.blur_gating.enabled = gating;
  SlamPipeline pipeline(config, w.camera, true);
  for (const RgbdFrame& f : w.frames) pipeline.process(f);
  EXPECT_TRUE(pipeline.finish().ok());
  return pipeline.frame_results();
}

constexpr double kSharpPx = 3.0;    // support phase
constexpr double kBlurredPx = 8.0;  // swing phase

// One rendering, one run with the gate and one without (a test process
// each would render the walk again).
TEST(BlurGating, BlurredFramesAreTrackedButNeverKeyframesWhichTheyBecomeWithoutTheGate) {
  const WalkingFrames w = tripod95(120);
  ASSERT_EQ(w.frames.size(), 120u);
  const std::vector<FrameResult> with = run(w, true), without = run(w, false);
  // With the gate: blurred frames are tracked, scored, never keyframes.
  {
    const std::vector<FrameResult>& results = with;
    ASSERT_EQ(results.size(), w.frames.size());
    int sharp = 0, sharp_flagged = 0, blurred = 0, blurred_flagged = 0, deferred = 0;
    for (size_t i = 0; i < results.size(); ++i) {
      const FrameResult& r = results[i];
      EXPECT_GT(r.sharpness, 0.0f) << "frame " << i << " scored";
      EXPECT_NE(r.status, TrackingStatus::kLost) << "frame " << i << " tracked";
      if (r.blurred) {
        EXPECT_FALSE(r.is_keyframe) << "frame " << i << " is blurred";
      }
      deferred += r.keyframe_deferred ? 1 : 0;
      if (w.blur_px[i] <= kSharpPx) {
        ++sharp;
        sharp_flagged += r.blurred ? 1 : 0;
      } else if (w.blur_px[i] >= kBlurredPx) {
        ++blurred;
        blurred_flagged += r.blurred ? 1 : 0;
      }
    }
    std::printf(
        "sharp frames (<= %.0f px) flagged: %d of %d; blurred (>= %.0f px): %d of %d; %d "
        "keyframes deferred\n",
        kSharpPx, sharp_flagged, sharp, kBlurredPx, blurred_flagged, blurred, deferred);
    ASSERT_GE(sharp, 10);
    ASSERT_GE(blurred, 10);
    EXPECT_GE(blurred_flagged, 0.8 * blurred) << "the gate rejects the swing phase's frames";
    EXPECT_LE(sharp_flagged, 0.1 * sharp) << "and keeps the support phase's";
    EXPECT_GT(deferred, 0) << "some keyframe had to wait for a sharp frame";
  }
  // Without it: keyframes come from blurred frames.
  {
    int on_blurred_with = 0, on_blurred_without = 0;
    for (size_t i = 1; i < w.frames.size(); ++i) {
      if (w.blur_px[i] < kBlurredPx) continue;
      on_blurred_with += with[i].is_keyframe ? 1 : 0;
      on_blurred_without += without[i].is_keyframe ? 1 : 0;
      EXPECT_FALSE(without[i].blurred) << "the gate off flags nothing";
      EXPECT_EQ(without[i].sharpness, 0.0f) << "nor scores frames that come without a score";
    }
    std::printf("keyframes on frames blurred >= %.0f px: %d with the gate, %d without\n",
                kBlurredPx, on_blurred_with, on_blurred_without);
    EXPECT_EQ(on_blurred_with, 0);
    EXPECT_GT(on_blurred_without, 0);
  }
}

TEST(BlurGating, TheAgentsScoreIsUsedWhenTheFrameCarriesOne) {
  const WalkingFrames w = tripod95(40);
  ASSERT_GE(w.frames.size(), 40u);
  SlamConfig config;
  config.backend.threaded = false;
  config.frontend.loop_closure.threaded = false;
  SlamPipeline pipeline(config, w.camera, true);
  for (size_t i = 0; i < 40; ++i) {
    RgbdFrame f = w.frames[i];
    // The agent's scores (frame message field): frames 20-25 are blurred.
    f.sharpness = i >= 20 && i <= 25 ? 100.0f : 1000.0f;
    const FrameResult r = pipeline.process(f);
    EXPECT_EQ(r.sharpness, f.sharpness) << "frame " << i;
    EXPECT_EQ(r.blurred, i >= 20 && i <= 25) << "frame " << i;
  }
  EXPECT_EQ(pipeline.counters().blurred, 6u);
}

}  // namespace
}  // namespace rgbd::slam

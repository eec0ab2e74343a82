// Loop closure by appearance on the walking robot's lap (messor_tripod95):
// with guided matching, revisits and relocalization off, nothing but the
// bag-of-words loop closure can tie the end of a lap to its start, as when
// the drift is beyond guided matching's window (the paper's large loops). The
// loop must be found, verified and closed, and the trajectory must be better
// for it.
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "clients/eval/trajectory_eval.hpp"
#include "common/sim/synthetic_source.hpp"
#include "slam_server/core/slam_pipeline.hpp"

namespace rgbd::slam {
namespace {

constexpr size_t kStride = 4;         // 7.5 Hz: 2 cm between frames
constexpr size_t kFrames30Hz = 1250;  // 1.2 laps of 1020 frames

struct Lap {
  CameraIntrinsics camera;
  std::vector<RgbdFrame> frames;
  Trajectory groundtruth;
};

const Lap& lap() {
  static const Lap walk = [] {
    Lap l;
    SyntheticSource::Options options;
    options.scene = "messor_tripod95";
    options.frames = kFrames30Hz;
    options.seed = 7;
    options.noise = 0.002;
    auto source = SyntheticSource::open(options);
    EXPECT_TRUE(source.ok()) << source.error();
    if (!source.ok()) return l;
    l.camera = (*source)->camera();
    const size_t n = kFrames30Hz / kStride;
    l.frames.resize(n);
    std::vector<bool> ok(n, false);
    // Two threads: rendering dominates the test's time.
    const auto render = [&](size_t first) {
      for (size_t i = first; i < n; i += 2) {
        auto frame = (*source)->render_frame(i * kStride);
        if (!frame.ok()) continue;
        l.frames[i] = std::move(*frame);
        l.frames[i].sequence = i;
        ok[i] = true;
      }
    };
    const auto start = std::chrono::steady_clock::now();
    std::thread other(render, 1);
    render(0);
    other.join();
    std::printf("rendered %zu frames in %.1f s\n", n,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    for (size_t i = 0; i < n; ++i) {
      EXPECT_TRUE(ok[i]) << "frame " << i * kStride;
      l.groundtruth.push_back((*source)->groundtruth()[i * kStride]);
    }
    return l;
  }();
  return walk;
}

struct LapRun {
  double ate_rmse_m = 0.0;
  PipelineCounters counters;
  std::vector<LoopRecord> loops;
};

LapRun run(const Lap& l, bool loop_closure) {
  SlamConfig config;
  config.backend.threaded = false;
  config.frontend.loop_closure.threaded = false;
  // Sequential solves (deterministic) after every keyframe dominate the
  // test's time; fewer iterations each, the final solve converges.
  config.backend.optimizer.max_iterations = 5;
  config.frontend.matching.max_hamming = 0;  // no guided matching
  config.frontend.keyframes.reuse_on_revisit = false;
  config.frontend.relocalization.enabled = false;
  config.frontend.loop_closure.enabled = loop_closure;
  SlamPipeline pipeline(config, l.camera, true);
  LapRun r;
  for (const RgbdFrame& f : l.frames) pipeline.process(f);
  EXPECT_TRUE(pipeline.finish().ok());
  r.loops = pipeline.loops();
  r.counters = pipeline.counters();
  auto ate = eval::evaluate_ate(l.groundtruth, pipeline.trajectory());
  EXPECT_TRUE(ate.ok()) << ate.error();
  if (ate.ok()) r.ate_rmse_m = ate->stats.rmse;
  return r;
}

TEST(LoopClosure, TheLapsEndIsTiedToItsStartAndTheTrajectoryImproves) {
  const Lap& l = lap();
  ASSERT_EQ(l.frames.size(), kFrames30Hz / kStride);
  const auto start = std::chrono::steady_clock::now();
  const LapRun without = run(l, false);
  const LapRun with = run(l, true);
  std::printf("two SLAM runs in %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  std::printf(
      "ATE rmse without loop closure %.2f mm, with %.2f mm; %zu loops closed, first at "
      "frame %zu (of %zu)\n",
      without.ate_rmse_m * 1e3, with.ate_rmse_m * 1e3, with.loops.size(),
      with.loops.empty() ? size_t{0} : static_cast<size_t>(with.loops[0].sequence),
      l.frames.size());
  EXPECT_TRUE(without.loops.empty());
  EXPECT_EQ(without.counters.loop_closures, 0u);
  ASSERT_FALSE(with.loops.empty()) << "no loop closed";
  EXPECT_EQ(with.counters.loop_closures, with.loops.size());
  EXPECT_EQ(with.counters.lost, 0u);
  // The first loop closes near the end of the lap (255 frames at 7.5 Hz),
  // onto one of the first keyframes.
  const LoopRecord& first = with.loops.front();
  EXPECT_GT(first.sequence, 200u);
  EXPECT_LT(first.loop_keyframe, 10u);
  EXPECT_GE(first.inliers, 40);
  EXPECT_LT(with.ate_rmse_m, 0.8 * without.ate_rmse_m);
}

}  // namespace
}  // namespace rgbd::slam

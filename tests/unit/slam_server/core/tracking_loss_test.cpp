// A forced tracking loss (blank frames in the middle of a sequence) is
// reported as lost, and tracking comes back against the map afterwards.
#include <gtest/gtest.h>

#include "clients/eval/trajectory_eval.hpp"
#include "common/sim/synthetic_source.hpp"
#include "slam_server/core/slam_pipeline.hpp"

namespace rgbd::slam {
namespace {

TEST(TrackingLoss, BlankFramesAreReportedAndTrackingRecovers) {
  SyntheticSource::Options options;
  options.scene = "desk";
  options.frames = 60;
  options.seed = 2;
  auto source = SyntheticSource::open(options);
  ASSERT_TRUE(source.ok()) << source.error();
  SlamConfig config;
  config.backend.threaded = false;  // deterministic
  config.frontend.loop_closure.threaded = false;
  SlamPipeline pipeline(config, (*source)->camera(), /*keep_frame_results=*/true);

  constexpr uint64_t kFirstBlank = 25, kLastBlank = 27;
  for (;;) {
    SourceItem item = (*source)->next();
    if (item.kind == SourceItem::Kind::kEnd) break;
    ASSERT_EQ(item.kind, SourceItem::Kind::kFrame);
    if (item.frame.sequence >= kFirstBlank && item.frame.sequence <= kLastBlank) {
      item.frame.color.setTo(cv::Scalar::all(0));
      item.frame.depth.setTo(0);
    }
    pipeline.process(item.frame);
  }
  ASSERT_TRUE(pipeline.finish().ok());

  const auto& results = pipeline.frame_results();
  ASSERT_EQ(results.size(), 60u);
  for (uint64_t i = kFirstBlank; i <= kLastBlank; ++i)
    EXPECT_EQ(results[i].status, TrackingStatus::kLost) << "frame " << i;
  EXPECT_EQ(pipeline.counters().lost, kLastBlank - kFirstBlank + 1);
  // Within a few frames the map is found again and stays found.
  for (size_t i = kLastBlank + 4; i < results.size(); ++i)
    EXPECT_EQ(results[i].status, TrackingStatus::kTracking) << "frame " << i;

  // The frames after the loss are where they belong.
  Trajectory after, truth_after;
  const Trajectory estimate = pipeline.trajectory();
  for (size_t i = kLastBlank + 4; i < estimate.size(); ++i) after.push_back(estimate[i]);
  Trajectory before;
  for (size_t i = 0; i < kFirstBlank; ++i) before.push_back(estimate[i]);
  Trajectory both = before;
  both.insert(both.end(), after.begin(), after.end());
  auto ate = eval::evaluate_ate((*source)->groundtruth(), both);
  ASSERT_TRUE(ate.ok());
  EXPECT_LT(ate->stats.max, 0.01) << "ATE rmse " << ate->stats.rmse;
}

}  // namespace
}  // namespace rgbd::slam

#include "common/sharpness.hpp"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "common/sim/synthetic_source.hpp"

namespace rgbd {
namespace {

TEST(Sharpness, BlurLowersTheScore) {
  SyntheticSource::Options options;
  options.scene = "desk";
  options.frames = 1;
  auto source = SyntheticSource::open(options);
  ASSERT_TRUE(source.ok()) << source.error();
  auto frame = (*source)->render_frame(0);
  ASSERT_TRUE(frame.ok());
  const float sharp = sharpness_score(frame->color);
  EXPECT_GT(sharp, 0.0f);
  EXPECT_EQ(sharp, sharpness_score(frame->color)) << "deterministic";
  float previous = sharp;
  for (int kernel : {3, 7, 15}) {
    cv::Mat blurred;
    cv::blur(frame->color, blurred, cv::Size(kernel, 1));  // horizontal motion blur
    const float score = sharpness_score(blurred);
    EXPECT_LT(score, previous) << "kernel " << kernel;
    previous = score;
  }
  EXPECT_LT(previous, 0.5f * sharp);
  EXPECT_EQ(sharpness_score(cv::Mat()), 0.0f);
}

}  // namespace
}  // namespace rgbd

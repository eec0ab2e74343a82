// The loop closer on plain keyframes (random ORB descriptors on random
// points, no images): the vocabulary trains on the first keyframes, a
// keyframe back at the first place is verified against its features and
// handed to the sink as a loop, in sequential and in threaded mode alike.
#include "slam_server/core/loop_closer.hpp"

#include <gtest/gtest.h>

#include "stage_test_data.hpp"

namespace rgbd::slam {
namespace {

constexpr int kPoints = 300;

struct Walk {
  CameraIntrinsics camera = testing::test_camera();
  std::vector<LoopKeyframe> keyframes;
  Pose true_return_pose = Pose::Identity();
};

// Keyframes 0-4 at the first place; 5-25 each at a place of its own; 26 back
// at the first place, its pose estimate drifted by 6 cm.
Walk make_walk() {
  Walk w;
  FeatureId next_feature = 0;
  const auto first_points = testing::world_points(kPoints, 10);
  const cv::Mat first_descriptors = testing::random_descriptors(kPoints, 11);
  std::vector<FeatureId> first_features;
  for (KeyframeId id = 0; id <= 26; ++id) {
    LoopKeyframe kf;
    kf.id = id;
    kf.sequence = id * 10;
    const bool first_place = id <= 4 || id == 26;
    const Pose truth = id == 26 ? testing::pose(0.02, 0, 0.01, 0.02) : Pose::Identity();
    const auto points = first_place ? first_points : testing::world_points(kPoints, 100 + id);
    const cv::Mat descriptors =
        first_place ? first_descriptors : testing::random_descriptors(kPoints, 200 + id);
    kf.keypoints = testing::observe(points, descriptors, truth, w.camera).prepared;
    kf.T_world_kf = truth;
    if (id == 26) {
      w.true_return_pose = truth;
      kf.T_world_kf.translation() += Eigen::Vector3d(0.06, 0, 0);  // drift
    }
    if (id == 0 || (!first_place)) {
      // The place's first keyframe anchors its points as features.
      std::vector<FeatureId> ids;
      for (int i = 0; i < kPoints; ++i) {
        MapFeature f;
        f.id = next_feature++;
        f.anchor = id;
        f.p_world = points[i];
        f.descriptor = descriptors.row(i).clone();
        kf.new_features.push_back(f);
        ids.push_back(f.id);
      }
      kf.features = ids;
      if (id == 0) first_features = ids;
    } else if (id <= 4) {
      kf.features = first_features;  // measured again
    }
    w.keyframes.push_back(std::move(kf));
  }
  return w;
}

struct LoopRun {
  std::vector<LoopConstraint> constraints;
  std::vector<LoopRecord> records;
  LoopCloserStats stats;
};

LoopRun run(const Walk& w, bool threaded) {
  LoopClosureConfig config;
  config.threaded = threaded;
  LoopRun r;
  {
    LoopCloser closer(
        config, w.camera, DepthNoiseConfig{}, RansacConfig{}, 42, [] { return nullptr; },
        [&r](LoopConstraint c) {
          r.constraints.push_back(std::move(c));
          return Status::success();
        });
    for (const LoopKeyframe& kf : w.keyframes) closer.add(kf);
    closer.finish();
    r.records = closer.loops();
    r.stats = closer.stats();
  }
  return r;
}

void expect_the_return_loop(const Walk& w, const LoopRun& r) {
  ASSERT_EQ(r.constraints.size(), 1u);
  ASSERT_EQ(r.records.size(), 1u);
  const LoopConstraint& loop = r.constraints[0];
  EXPECT_EQ(loop.keyframe, 26u);
  EXPECT_LE(loop.loop_keyframe, 4u);
  EXPECT_EQ(loop.edge.from, loop.loop_keyframe);
  EXPECT_EQ(loop.edge.to, 26u);
  EXPECT_GE(loop.measurements.size(), 200u);
  for (const FeatureMeasurement& m : loop.measurements) {
    EXPECT_EQ(m.keyframe, 26u);
    EXPECT_LT(m.feature, static_cast<FeatureId>(kPoints));  // the first place's features
  }
  // The edge puts keyframe 26 where it truly is relative to the old one (at
  // the identity), not where the drifted estimate had it.
  EXPECT_LT((loop.edge.T_from_to.translation() - w.true_return_pose.translation()).norm(), 1e-3);
  EXPECT_NEAR(r.records[0].correction_m, 0.06, 2e-3);
  EXPECT_EQ(r.records[0].sequence, 260u);
  EXPECT_EQ(r.stats.loops, 1u);
  EXPECT_EQ(r.stats.keyframes, 27u);
  EXPECT_GT(r.stats.vocabulary_words, 100u);
}

TEST(LoopCloser, ClosesTheLoopOfAKeyframeBackAtAnEarlierPlace) {
  const Walk w = make_walk();
  expect_the_return_loop(w, run(w, false));
}

TEST(LoopCloser, TheThreadFindsTheSameLoop) {
  const Walk w = make_walk();
  const LoopRun sequential = run(w, false);
  const LoopRun threaded = run(w, true);
  expect_the_return_loop(w, threaded);
  ASSERT_EQ(threaded.constraints.size(), sequential.constraints.size());
  EXPECT_TRUE(threaded.constraints[0].edge.T_from_to.isApprox(
      sequential.constraints[0].edge.T_from_to, 1e-12));
}

TEST(LoopCloser, NoLoopWithoutARevisitAndNoneWhenDisabled) {
  Walk w = make_walk();
  w.keyframes.pop_back();  // never comes back
  const LoopRun r = run(w, false);
  EXPECT_TRUE(r.constraints.empty());
  EXPECT_EQ(r.stats.loops, 0u);

  LoopClosureConfig off;
  off.enabled = false;
  int handed = 0;
  LoopCloser closer(
      off, w.camera, DepthNoiseConfig{}, RansacConfig{}, 42, [] { return nullptr; },
      [&](LoopConstraint) {
        ++handed;
        return Status::success();
      });
  for (const LoopKeyframe& kf : make_walk().keyframes) closer.add(kf);
  closer.finish();
  EXPECT_EQ(handed, 0);
  EXPECT_EQ(closer.stats().keyframes, 0u);
}

TEST(LoopCloser, ALoopTheBackEndRefusesIsCountedNotReported) {
  const Walk w = make_walk();
  LoopClosureConfig config;
  config.threaded = false;
  LoopCloser closer(
      config, w.camera, DepthNoiseConfig{}, RansacConfig{}, 42, [] { return nullptr; },
      [](LoopConstraint) { return Status::failure("unknown keyframe"); });
  for (const LoopKeyframe& kf : w.keyframes) closer.add(kf);
  closer.finish();
  EXPECT_TRUE(closer.loops().empty());
  EXPECT_EQ(closer.stats().refused_loops, 1u);
  EXPECT_EQ(closer.stats().loops, 0u);
}

}  // namespace
}  // namespace rgbd::slam

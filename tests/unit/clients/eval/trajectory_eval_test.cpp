// Synthetic cases for the evaluation layer: association rules, alignment,
// statistics and RPE pair selection, each with an answer known by hand.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "clients/eval/trajectory_eval.hpp"

namespace rgbd::eval {
namespace {

constexpr int64_t kMs = 1'000'000;

StampedPose pose_at(int64_t stamp_ns, const Pose& T_world_cam = Pose::Identity()) {
  StampedPose p;
  p.stamp_ns = stamp_ns;
  p.T_world_cam = T_world_cam;
  return p;
}

Trajectory stamps_only(const std::vector<int64_t>& stamps_ns) {
  Trajectory t;
  for (int64_t s : stamps_ns) t.push_back(pose_at(s));
  return t;
}

Pose make_pose(const Eigen::Vector3d& axis, double angle_rad, const Eigen::Vector3d& t) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

// A smooth, non-planar camera path sampled every step_ns.
Trajectory wavy_trajectory(int count, int64_t step_ns) {
  Trajectory t;
  for (int k = 0; k < count; ++k) {
    const double s = 0.05 * k;
    t.push_back(pose_at(1'000'000'000'000LL + k * step_ns,
                        make_pose(Eigen::Vector3d(std::sin(s), 1.0, 0.3), 0.2 * s,
                                  Eigen::Vector3d(std::cos(s), std::sin(2 * s), 0.1 * s))));
  }
  return t;
}

TEST(TrajectoryEvalAssociate, IsOneToOneGreedyBySmallestDifference) {
  // 2 ms prefers 0 ms (|dt| 2) over 10 ms; 3 ms would too, but 0 ms is taken
  // by then, and 10 ms (|dt| 7) is its best remaining partner.
  const auto pairs = associate(stamps_only({0, 10 * kMs}), stamps_only({3 * kMs, 2 * kMs}));
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].first_stamp_ns, 0);
  EXPECT_EQ(pairs[0].second_stamp_ns, 2 * kMs);
  EXPECT_EQ(pairs[0].second_index, 1u);
  EXPECT_EQ(pairs[1].first_stamp_ns, 10 * kMs);
  EXPECT_EQ(pairs[1].second_stamp_ns, 3 * kMs);
}

TEST(TrajectoryEvalAssociate, LeavesAPoseUnpairedWhenItsOnlyPartnerIsTaken) {
  const auto pairs = associate(stamps_only({0, 100 * kMs}), stamps_only({1 * kMs, 2 * kMs}));
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].first_stamp_ns, 0);
  EXPECT_EQ(pairs[0].second_stamp_ns, 1 * kMs);
}

TEST(TrajectoryEvalAssociate, MaxDifferenceIsExclusive) {
  EXPECT_TRUE(associate(stamps_only({0}), stamps_only({20 * kMs})).empty());
  EXPECT_EQ(associate(stamps_only({0}), stamps_only({20 * kMs - 1})).size(), 1u);
  EXPECT_EQ(associate(stamps_only({30 * kMs}), stamps_only({0}), 40 * kMs).size(), 1u);
  EXPECT_TRUE(associate(stamps_only({30 * kMs}), stamps_only({0}), 30 * kMs).empty());
}

TEST(TrajectoryEvalAssociate, OffsetIsAddedToTheSecondStamps) {
  const auto pairs = associate(stamps_only({1'000 * kMs}), stamps_only({0}), 20 * kMs, 1'000 * kMs);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].second_stamp_ns, 0);
  EXPECT_TRUE(associate(stamps_only({1'000 * kMs}), stamps_only({0})).empty());
}

TEST(TrajectoryEvalAssociate, TieGoesToTheSmallerFirstStampAndResultIsSortedByFirst) {
  // 5 ms is exactly between 0 and 10 ms; the input is deliberately unsorted.
  const auto pairs =
      associate(stamps_only({30 * kMs, 10 * kMs, 0}), stamps_only({31 * kMs, 5 * kMs}));
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].first_stamp_ns, 0);
  EXPECT_EQ(pairs[0].first_index, 2u);
  EXPECT_EQ(pairs[1].first_stamp_ns, 30 * kMs);
  EXPECT_EQ(pairs[1].second_stamp_ns, 31 * kMs);
}

TEST(TrajectoryEvalAssociate, EmptyInputsGiveNoPairs) {
  EXPECT_TRUE(associate({}, stamps_only({0})).empty());
  EXPECT_TRUE(associate(stamps_only({0}), {}).empty());
}

TEST(TrajectoryEvalSortedUnique, SortsAndKeepsTheLastPoseOfADuplicateStamp) {
  Trajectory t = stamps_only({20, 10, 20});
  t[2].T_world_cam.translation() = Eigen::Vector3d(1, 2, 3);
  const Trajectory u = sorted_unique(t);
  ASSERT_EQ(u.size(), 2u);
  EXPECT_EQ(u[0].stamp_ns, 10);
  EXPECT_EQ(u[1].stamp_ns, 20);
  EXPECT_EQ(u[1].T_world_cam.translation(), Eigen::Vector3d(1, 2, 3));
}

TEST(TrajectoryEvalAlign, RecoversAKnownRigidTransform) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const Pose T_data_model =
      make_pose(Eigen::Vector3d(0.3, -0.5, 0.8), 2.5, Eigen::Vector3d(4.0, -2.0, 0.5));
  std::vector<Eigen::Vector3d> model;
  std::vector<Eigen::Vector3d> data;
  for (int k = 0; k < 50; ++k) {
    model.emplace_back(uniform(rng), uniform(rng), uniform(rng));
    data.push_back(T_data_model * model.back());
  }
  const Result<Pose> T = align_rigid(model, data);
  ASSERT_TRUE(T.ok()) << T.error();
  EXPECT_TRUE(T->matrix().isApprox(T_data_model.matrix(), 1e-12));
}

TEST(TrajectoryEvalAlign, NeverReturnsAReflection) {
  // The data are the model mirrored in a plane: the best orthogonal fit is a
  // reflection, which must be turned into a proper rotation.
  std::vector<Eigen::Vector3d> model{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {-1, 2, 0.5}};
  std::vector<Eigen::Vector3d> data;
  for (const auto& p : model) data.emplace_back(p.x(), p.y(), -p.z());
  const Result<Pose> T = align_rigid(model, data);
  ASSERT_TRUE(T.ok());
  EXPECT_NEAR(T->linear().determinant(), 1.0, 1e-12);
}

TEST(TrajectoryEvalAlign, RejectsMismatchedOrTooFewPoints) {
  EXPECT_FALSE(align_rigid({{0, 0, 0}}, {{0, 0, 0}}).ok());
  EXPECT_FALSE(align_rigid({{0, 0, 0}, {1, 0, 0}}, {{0, 0, 0}}).ok());
}

TEST(TrajectoryEvalStats, MatchesNumpyDefinitions) {
  const ErrorStats s = compute_stats({4.0, 1.0, 3.0, 2.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);  // mean of the two middle values
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population std, ddof 0
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(compute_stats({3.0, 1.0, 2.0}).median, 2.0);
  EXPECT_EQ(compute_stats({}).count, 0u);
}

TEST(TrajectoryEvalAte, IsZeroForGroundTruthInAnotherWorldFrame) {
  const Trajectory gt = wavy_trajectory(120, 10 * kMs);
  const Pose T_est_gt =
      make_pose(Eigen::Vector3d(-0.055, 0.593, -0.804), 36.0 * M_PI / 180.0, {-0.63, 0.82, 0.65});
  Trajectory est;
  for (const StampedPose& p : gt)
    est.push_back(pose_at(p.stamp_ns + 3 * kMs, T_est_gt * p.T_world_cam));  // 3 ms late

  const Result<AteResult> ate = evaluate_ate(gt, est);
  ASSERT_TRUE(ate.ok()) << ate.error();
  EXPECT_EQ(ate->stats.count, 120u);
  EXPECT_LT(ate->stats.rmse, 1e-12);
  EXPECT_LT(ate->stats.max, 1e-12);
  EXPECT_TRUE(ate->T_gt_est.matrix().isApprox(T_est_gt.inverse().matrix(), 1e-12));
  ASSERT_EQ(ate->pairs.size(), 120u);
  EXPECT_EQ(ate->pairs[5].gt_stamp_ns, gt[5].stamp_ns);
  EXPECT_EQ(ate->pairs[5].est_stamp_ns, gt[5].stamp_ns + 3 * kMs);
}

TEST(TrajectoryEvalAte, MeasuresAKnownOffsetOfOnePose) {
  // Two far-apart clusters pin the alignment; moving one pose of many by
  // 1 cm perturbs the fit only slightly, the error stays concentrated there.
  Trajectory gt = wavy_trajectory(200, 10 * kMs);
  Trajectory est = gt;
  est[100].T_world_cam.translation() += Eigen::Vector3d(0.01, 0, 0);
  const Result<AteResult> ate = evaluate_ate(gt, est);
  ASSERT_TRUE(ate.ok());
  EXPECT_NEAR(ate->stats.max, 0.01, 2e-4);
  EXPECT_NEAR(ate->pairs[100].error_m, ate->stats.max, 1e-15);
}

TEST(TrajectoryEvalAte, FailsWithAReasonWhenNothingAssociates) {
  const Trajectory gt = wavy_trajectory(10, 10 * kMs);
  Trajectory est = gt;
  for (StampedPose& p : est) p.stamp_ns += 1'000'000 * kMs;
  const Result<AteResult> ate = evaluate_ate(gt, est);
  ASSERT_FALSE(ate.ok());
  EXPECT_NE(ate.error().find("0 pose pair"), std::string::npos) << ate.error();
}

TEST(TrajectoryEvalRpe, IsZeroForGroundTruthInAnotherWorldFrameAndDropsPairsEndingLast) {
  const Trajectory gt = wavy_trajectory(50, 10 * kMs);
  Trajectory est;
  const Pose T = make_pose(Eigen::Vector3d(1, 2, 3), 1.0, {5, 6, 7});
  for (const StampedPose& p : gt) est.push_back(pose_at(p.stamp_ns, T * p.T_world_cam));
  const Result<RpeResult> rpe = evaluate_rpe(gt, est);
  ASSERT_TRUE(rpe.ok()) << rpe.error();
  EXPECT_EQ(rpe->pairs.size(), 48u);  // (48, 49) ends on the last pose, (49, 49) too
  EXPECT_LT(rpe->trans_m.max, 1e-12);
  EXPECT_LT(rpe->rot_deg.max, 1e-5);  // acos near 1 resolves ~1e-8 rad only
  EXPECT_LT(rpe->paper_trans_m.max, 1e-12);
}

TEST(TrajectoryEvalRpe, ScriptAndPaperFormulasDifferAsDerived) {
  // Ground truth moves 1 m along x; the estimate moves the same but also
  // turns 90 deg about z. Script: |t_P - R_P t_Q| = sqrt(2); paper: |t_P - t_Q| = 0.
  const Pose moved = make_pose(Eigen::Vector3d::UnitZ(), 0.0, {1, 0, 0});
  const Pose moved_turned = make_pose(Eigen::Vector3d::UnitZ(), M_PI / 2, {1, 0, 0});
  const Trajectory gt{pose_at(0), pose_at(10 * kMs, moved), pose_at(20 * kMs, moved),
                      pose_at(30 * kMs, moved)};
  const Trajectory est{pose_at(0), pose_at(10 * kMs, moved_turned), pose_at(20 * kMs, moved_turned),
                       pose_at(30 * kMs, moved_turned)};
  const Result<RpeResult> rpe = evaluate_rpe(gt, est);
  ASSERT_TRUE(rpe.ok()) << rpe.error();
  ASSERT_EQ(rpe->pairs.size(), 2u);
  EXPECT_NEAR(rpe->pairs[0].trans_error_m, std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(rpe->pairs[0].paper_trans_error_m, 0.0, 1e-12);
  EXPECT_NEAR(rpe->pairs[0].rot_error_deg, 90.0, 1e-9);
  EXPECT_NEAR(rpe->pairs[1].trans_error_m, 0.0, 1e-12);
}

TEST(TrajectoryEvalRpe, SkipsPairsFarFromGroundTruth) {
  // Ground truth every 10 ms with a gap from 100 to 200 ms (median interval
  // 10 ms, limit 20 ms): estimate stamps 130..170 ms are more than 20 ms from
  // any gt stamp, so pairs (12,13) .. (17,18) are skipped.
  std::vector<int64_t> gt_stamps;
  for (int k = 0; k <= 10; ++k) gt_stamps.push_back(k * 10 * kMs);
  for (int k = 20; k <= 30; ++k) gt_stamps.push_back(k * 10 * kMs);
  std::vector<int64_t> est_stamps;
  for (int k = 0; k <= 30; ++k) est_stamps.push_back(k * 10 * kMs);
  const Result<RpeResult> rpe = evaluate_rpe(stamps_only(gt_stamps), stamps_only(est_stamps));
  ASSERT_TRUE(rpe.ok()) << rpe.error();
  EXPECT_EQ(rpe->pairs.size(), 29u - 6u);
  for (const RpePair& p : rpe->pairs) {
    EXPECT_FALSE(p.est_stamp_0_ns > 120 * kMs && p.est_stamp_0_ns < 180 * kMs);
    EXPECT_FALSE(p.est_stamp_1_ns > 120 * kMs && p.est_stamp_1_ns < 180 * kMs);
  }
}

TEST(TrajectoryEvalRpe, PerSecondPairsPosesOneSecondApart) {
  std::vector<int64_t> stamps;
  for (int k = 0; k <= 30; ++k) stamps.push_back(k * 100 * kMs);  // 0 .. 3 s
  const Result<RpeResult> rpe =
      evaluate_rpe(stamps_only(stamps), stamps_only(stamps), RpeOptions{1.0, DeltaUnit::kSeconds});
  ASSERT_TRUE(rpe.ok()) << rpe.error();
  // i = 0..19 pair with i + 10; i = 20 would end on the last pose (3 s).
  ASSERT_EQ(rpe->pairs.size(), 20u);
  for (const RpePair& p : rpe->pairs) EXPECT_EQ(p.est_stamp_1_ns - p.est_stamp_0_ns, 1000 * kMs);
}

TEST(TrajectoryEvalRpe, RejectsBadDeltaAndTooShortEstimates) {
  const Trajectory gt = wavy_trajectory(10, 10 * kMs);
  EXPECT_FALSE(evaluate_rpe(gt, gt, RpeOptions{0.0, DeltaUnit::kFrames}).ok());
  EXPECT_FALSE(evaluate_rpe(gt, gt, RpeOptions{1.5, DeltaUnit::kFrames}).ok());
  const Trajectory three(gt.begin(), gt.begin() + 3);  // a single pair survives
  EXPECT_FALSE(evaluate_rpe(gt, three).ok());
  EXPECT_FALSE(evaluate_rpe(gt, {}).ok());
}

TEST(TrajectoryEvalReport, KeepsAteWhenRpeIsUnavailable) {
  const Trajectory gt = wavy_trajectory(10, 10 * kMs);
  const Trajectory est(gt.begin(), gt.begin() + 3);
  const Result<EvaluationReport> report = evaluate(gt, est);
  ASSERT_TRUE(report.ok()) << report.error();
  EXPECT_EQ(report->ate.stats.count, 3u);
  EXPECT_FALSE(report->rpe_per_frame.has_value());
  EXPECT_FALSE(report->rpe_per_frame_error.empty());
  const std::string table = format_report_table(*report);
  EXPECT_NE(table.find("not available"), std::string::npos) << table;
  const std::string json = format_report_json(*report, "g\"t", "est");
  EXPECT_NE(json.find("\"groundtruth\": \"g\\\"t\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"available\": false"), std::string::npos) << json;
}

}  // namespace
}  // namespace rgbd::eval

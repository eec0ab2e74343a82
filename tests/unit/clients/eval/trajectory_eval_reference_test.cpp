// Reproduces every number in ../shared/data/reference_trajectories/README.txt,
// which TUM's own associate.py / evaluate_ate.py / evaluate_rpe.py computed.
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "clients/eval/trajectory_eval.hpp"
#include "common/tum_io.hpp"
#include "tests/test_data.hpp"

namespace rgbd::eval {
namespace {

// The README prints 7 decimals, i.e. values rounded to +-5e-8; a little more
// leaves room for the last-bit differences of numpy's summation order.
constexpr double kTolerance = 5.5e-8;

constexpr const char* kFullGt = "reference_trajectories/freiburg1_xyz-groundtruth.txt";
constexpr const char* kWindowGt = "rgbd_dataset_freiburg1_xyz/groundtruth.txt";
constexpr const char* kRgbdslam = "reference_trajectories/freiburg1_xyz-rgbdslam.txt";
constexpr const char* kDrift = "reference_trajectories/freiburg1_xyz-rgbdslam_drift.txt";
constexpr const char* kWindow = "reference_trajectories/freiburg1_xyz-rgbdslam_window200.txt";
constexpr const char* kOpen3d = "reference_trajectories/fr1_xyz_200_open3d_odometry.txt";
constexpr const char* kIdentity = "reference_trajectories/fr1_xyz_200_identity.txt";

struct AteRow {
  size_t pairs;
  double rmse, mean, median, std, min, max;
};
struct RpeRow {
  size_t pairs;
  double trans_rmse, trans_mean, trans_median, rot_rmse, rot_mean, rot_median;
};
struct PaperRow {
  double rmse, mean, median;
};

struct ReferenceCase {
  const char* name;
  const char* groundtruth;
  const char* estimate;
  AteRow ate;
  RpeRow per_frame;
  RpeRow per_second;
  PaperRow paper_per_frame;
  PaperRow paper_per_second;
};

// Transcribed from README.txt. The paper-formula rows are listed there for
// rgbdslam full, rgbdslam window and Open3D; for the static camera they are
// "identical to the table"; for _drift none are listed (0 = not checked).
const ReferenceCase kCases[] = {
    {"rgbdslam_full",
     kFullGt,
     kRgbdslam,
     {786, 0.0134735, 0.0120295, 0.0111758, 0.0060684, 0.0009387, 0.0347272},
     {783, 0.0057634, 0.0048165, 0.0041233, 0.3529690, 0.3000803, 0.2629550},
     {753, 0.0212174, 0.0195237, 0.0193086, 0.9344805, 0.8414723, 0.8010853},
     {0.0057597, 0.0048145, 0.0041407},
     {0.0215538, 0.0197272, 0.0193957}},
    {"rgbdslam_drift_full",
     kFullGt,
     kDrift,
     {786, 0.0134735, 0.0120295, 0.0111757, 0.0060685, 0.0009392, 0.0347276},
     {783, 0.0057635, 0.0048165, 0.0041230, 0.3529694, 0.3000821, 0.2629056},
     {753, 0.0212175, 0.0195237, 0.0193081, 0.9344840, 0.8414758, 0.8010790},
     {0, 0, 0},
     {0, 0, 0}},
    {"rgbdslam_window",
     kWindowGt,
     kWindow,
     {192, 0.0136435, 0.0122779, 0.0117048, 0.0059495, 0.0024825, 0.0298313},
     {190, 0.0062172, 0.0052952, 0.0045376, 0.3602573, 0.2864178, 0.2309069},
     {162, 0.0215791, 0.0201735, 0.0188757, 0.7800029, 0.7068250, 0.6664499},
     {0.0062059, 0.0052899, 0.0045362},
     {0.0220738, 0.0204452, 0.0187488}},
    {"open3d_window",
     kWindowGt,
     kOpen3d,
     {200, 0.0212307, 0.0198798, 0.0190372, 0.0074521, 0.0050108, 0.0371864},
     {198, 0.0058408, 0.0051371, 0.0043795, 0.3979302, 0.3493784, 0.3201327},
     {169, 0.0251582, 0.0237010, 0.0237009, 1.1788009, 1.0949538, 1.0555214},
     {0.0058523, 0.0051435, 0.0044449},
     {0.0257146, 0.0241720, 0.0239376}},
    {"identity_window",
     kWindowGt,
     kIdentity,
     {200, 0.1649232, 0.1486698, 0.1431781, 0.0713931, 0.0264269, 0.3134905},
     {198, 0.0117781, 0.0109609, 0.0114878, 0.7114947, 0.6275726, 0.5643355},
     {169, 0.2735645, 0.2482808, 0.2635700, 9.7246419, 8.8728734, 8.1552685},
     {0.0117781, 0.0109609, 0.0114878},
     {0.2735645, 0.2482808, 0.2635700}},
};

// Names the case in test listings instead of dumping its bytes.
void PrintTo(const ReferenceCase& c, std::ostream* os) {
  *os << c.name;
}

std::vector<ReferenceCase> window_cases() {
  std::vector<ReferenceCase> cases;
  for (const ReferenceCase& c : kCases)
    if (std::string(c.groundtruth) == kWindowGt) cases.push_back(c);
  return cases;
}

class TrajectoryEvalReference : public ::testing::TestWithParam<ReferenceCase> {
 protected:
  void SetUp() override {
    RGBD_REQUIRE_DATA(GetParam().groundtruth);
    RGBD_REQUIRE_DATA(GetParam().estimate);
    Result<Trajectory> gt = read_trajectory(test::data_path(GetParam().groundtruth));
    ASSERT_TRUE(gt.ok()) << gt.error();
    Result<Trajectory> est = read_trajectory(test::data_path(GetParam().estimate));
    ASSERT_TRUE(est.ok()) << est.error();
    gt_ = *gt;
    est_ = *est;
  }

  Trajectory gt_;
  Trajectory est_;
};

void expect_rpe(const RpeResult& rpe, const RpeRow& row, const PaperRow& paper) {
  EXPECT_EQ(rpe.pairs.size(), row.pairs);
  EXPECT_NEAR(rpe.trans_m.rmse, row.trans_rmse, kTolerance);
  EXPECT_NEAR(rpe.trans_m.mean, row.trans_mean, kTolerance);
  EXPECT_NEAR(rpe.trans_m.median, row.trans_median, kTolerance);
  EXPECT_NEAR(rpe.rot_deg.rmse, row.rot_rmse, kTolerance);
  EXPECT_NEAR(rpe.rot_deg.mean, row.rot_mean, kTolerance);
  EXPECT_NEAR(rpe.rot_deg.median, row.rot_median, kTolerance);
  if (paper.rmse > 0.0) {
    EXPECT_NEAR(rpe.paper_trans_m.rmse, paper.rmse, kTolerance);
    EXPECT_NEAR(rpe.paper_trans_m.mean, paper.mean, kTolerance);
    EXPECT_NEAR(rpe.paper_trans_m.median, paper.median, kTolerance);
  }
}

TEST_P(TrajectoryEvalReference, Ate) {
  const Result<AteResult> ate = evaluate_ate(gt_, est_);
  ASSERT_TRUE(ate.ok()) << ate.error();
  const AteRow& row = GetParam().ate;
  EXPECT_EQ(ate->stats.count, row.pairs);
  EXPECT_EQ(ate->pairs.size(), row.pairs);
  EXPECT_NEAR(ate->stats.rmse, row.rmse, kTolerance);
  EXPECT_NEAR(ate->stats.mean, row.mean, kTolerance);
  EXPECT_NEAR(ate->stats.median, row.median, kTolerance);
  EXPECT_NEAR(ate->stats.std, row.std, kTolerance);
  EXPECT_NEAR(ate->stats.min, row.min, kTolerance);
  EXPECT_NEAR(ate->stats.max, row.max, kTolerance);
}

TEST_P(TrajectoryEvalReference, RpePerFrame) {
  const Result<RpeResult> rpe = evaluate_rpe(gt_, est_, RpeOptions{1.0, DeltaUnit::kFrames});
  ASSERT_TRUE(rpe.ok()) << rpe.error();
  expect_rpe(*rpe, GetParam().per_frame, GetParam().paper_per_frame);
}

TEST_P(TrajectoryEvalReference, RpePerSecond) {
  const Result<RpeResult> rpe = evaluate_rpe(gt_, est_, RpeOptions{1.0, DeltaUnit::kSeconds});
  ASSERT_TRUE(rpe.ok()) << rpe.error();
  expect_rpe(*rpe, GetParam().per_second, GetParam().paper_per_second);
}

// The whole report (what slam_eval prints) carries the same numbers.
TEST_P(TrajectoryEvalReference, Report) {
  const Result<EvaluationReport> report = evaluate(gt_, est_);
  ASSERT_TRUE(report.ok()) << report.error();
  EXPECT_NEAR(report->ate.stats.rmse, GetParam().ate.rmse, kTolerance);
  ASSERT_TRUE(report->rpe_per_frame.has_value()) << report->rpe_per_frame_error;
  ASSERT_TRUE(report->rpe_per_second.has_value()) << report->rpe_per_second_error;
  expect_rpe(*report->rpe_per_frame, GetParam().per_frame, GetParam().paper_per_frame);
  expect_rpe(*report->rpe_per_second, GetParam().per_second, GetParam().paper_per_second);
}

// README: "using the full ground truth instead gives identical numbers for
// all window rows".
class TrajectoryEvalReferenceWindowOnFullGt : public TrajectoryEvalReference {};

TEST_P(TrajectoryEvalReferenceWindowOnFullGt, AgreesWithTheWindowRow) {
  RGBD_REQUIRE_DATA(kFullGt);
  Result<Trajectory> full = read_trajectory(test::data_path(kFullGt));
  ASSERT_TRUE(full.ok()) << full.error();
  const Result<EvaluationReport> report = evaluate(*full, est_);
  ASSERT_TRUE(report.ok()) << report.error();
  EXPECT_EQ(report->ate.stats.count, GetParam().ate.pairs);
  EXPECT_NEAR(report->ate.stats.rmse, GetParam().ate.rmse, kTolerance);
  ASSERT_TRUE(report->rpe_per_frame.has_value());
  ASSERT_TRUE(report->rpe_per_second.has_value());
  expect_rpe(*report->rpe_per_frame, GetParam().per_frame, GetParam().paper_per_frame);
  expect_rpe(*report->rpe_per_second, GetParam().per_second, GetParam().paper_per_second);
}

INSTANTIATE_TEST_SUITE_P(Readme, TrajectoryEvalReference, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<ReferenceCase>& info) {
                           return std::string(info.param.name);
                         });
INSTANTIATE_TEST_SUITE_P(Readme, TrajectoryEvalReferenceWindowOnFullGt,
                         ::testing::ValuesIn(window_cases()),
                         [](const ::testing::TestParamInfo<ReferenceCase>& info) {
                           return std::string(info.param.name);
                         });

// The _drift file is rgbdslam in another world frame: the alignment must
// recover that frame (README: 36.0 deg about (-0.055, 0.593, -0.804)).
TEST(TrajectoryEvalReferenceDrift, AlignmentRecoversTheWorldFrameChange) {
  RGBD_REQUIRE_DATA(kFullGt);
  RGBD_REQUIRE_DATA(kRgbdslam);
  RGBD_REQUIRE_DATA(kDrift);
  const Result<Trajectory> gt = read_trajectory(test::data_path(kFullGt));
  const Result<Trajectory> plain = read_trajectory(test::data_path(kRgbdslam));
  const Result<Trajectory> drift = read_trajectory(test::data_path(kDrift));
  ASSERT_TRUE(gt.ok() && plain.ok() && drift.ok());
  const Result<AteResult> a = evaluate_ate(*gt, *plain);
  const Result<AteResult> b = evaluate_ate(*gt, *drift);
  ASSERT_TRUE(a.ok() && b.ok());
  // T_gt_drift = T_gt_plain * T_plain_drift, so this is T_drift_plain.
  const Pose T_drift_plain = b->T_gt_est.inverse() * a->T_gt_est;
  const Eigen::AngleAxisd rotation(T_drift_plain.linear());
  EXPECT_NEAR(rotation.angle() * 180.0 / M_PI, 36.0, 0.05);
  EXPECT_GT(rotation.axis().dot(Eigen::Vector3d(-0.055, 0.593, -0.804).normalized()), 0.999);
}

}  // namespace
}  // namespace rgbd::eval

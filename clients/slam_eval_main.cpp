// slam_eval: scores an estimated trajectory against ground truth with the
// TUM RGB-D benchmark's metrics (ATE, RPE per frame, RPE per second), and
// optionally draws the paper's figures as SVG.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "clients/eval/eval_plots.hpp"
#include "clients/eval/trajectory_eval.hpp"
#include "common/file_io.hpp"
#include "common/tum_io.hpp"

namespace {

// Exit codes, documented in --help.
constexpr int kExitOk = 0;
constexpr int kExitBadInput = 1;   // missing, unreadable or malformed file
constexpr int kExitNoPairs = 2;    // nothing to compare (no association)
constexpr int kExitBadOutput = 3;  // the JSON file or a plot could not be written

int fail(int code, const std::string& message) {
  std::cerr << "slam_eval: error: " << message << "\n";
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Evaluates an estimated camera trajectory against ground truth, as the TUM RGB-D "
      "benchmark's evaluate_ate.py and evaluate_rpe.py do (--fixed_delta --delta 1, units f "
      "and s).\nBoth files: 'timestamp tx ty tz qx qy qz qw' per line, '#' starts a comment.",
      "slam_eval"};
  std::string groundtruth_path;
  std::string estimate_path;
  std::string json_path;
  double max_dt_s = 0.02;
  app.add_option("--groundtruth,-g", groundtruth_path, "ground-truth trajectory (TUM format)")
      ->required();
  app.add_option("--estimate,-e", estimate_path, "estimated trajectory (TUM format)")->required();
  app.add_option("--max-dt", max_dt_s,
                 "largest time difference for associating poses, seconds (exclusive)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  std::string plots_dir;
  std::string frame_stats_path;
  app.add_option("--json", json_path, "also write the summary numbers to this JSON file");
  auto* plots = app.add_option(
      "--plots", plots_dir,
      "also write SVG figures into this directory (created if missing): trajectory.svg "
      "(aligned estimate vs ground truth, top view x-y and side view x-z), ate.svg (ATE per "
      "associated pose over time), rpe.svg (translational and rotational RPE per frame), and "
      "map_matches.svg with --frame-stats");
  app.add_option(
         "--frame-stats", frame_stats_path,
         "per-frame counts from slam_server --frame-stats (CSV): adds map_matches.svg "
         "(matched map features and VO inliers per frame, and the sharpness per frame when the "
         "file has it)")
      ->needs(plots);
  app.footer(
      "Exit codes: 0 success, 1 missing or malformed input file, 2 no pose pairs associate, "
      "3 the JSON file or a plot cannot be written; command-line errors use CLI11's codes. A "
      "malformed --frame-stats file is a malformed input file (1).");
  CLI11_PARSE(app, argc, argv);

  const auto load = [](const std::string& role, const std::string& path) {
    rgbd::Result<rgbd::Trajectory> t = rgbd::read_trajectory(path);
    if (!t) return rgbd::Result<rgbd::Trajectory>::failure(role + ": " + t.error());
    if (t->empty())
      return rgbd::Result<rgbd::Trajectory>::failure(role + ": '" + path + "' contains no poses");
    return t;
  };
  rgbd::Result<rgbd::Trajectory> groundtruth = load("ground truth", groundtruth_path);
  if (!groundtruth) return fail(kExitBadInput, groundtruth.error());
  rgbd::Result<rgbd::Trajectory> estimate = load("estimate", estimate_path);
  if (!estimate) return fail(kExitBadInput, estimate.error());
  // Read before evaluating so a bad file fails fast, before any output.
  std::optional<std::vector<rgbd::eval::FrameStatsRow>> frame_stats;
  if (!frame_stats_path.empty()) {
    auto rows = rgbd::eval::read_frame_stats(frame_stats_path);
    if (!rows) return fail(kExitBadInput, "frame stats: " + rows.error());
    frame_stats = std::move(*rows);
  }

  rgbd::eval::EvaluationOptions options;
  options.max_dt_ns = std::llround(max_dt_s * 1e9);
  rgbd::Result<rgbd::eval::EvaluationReport> report =
      rgbd::eval::evaluate(*groundtruth, *estimate, options);
  if (!report) return fail(kExitNoPairs, report.error());

  std::cout << "ground truth: " << groundtruth_path << " (" << groundtruth->size() << " poses)\n"
            << "estimate:     " << estimate_path << " (" << estimate->size() << " poses)\n\n"
            << rgbd::eval::format_report_table(*report);

  if (!json_path.empty()) {
    const rgbd::Status written = rgbd::write_file_atomically(
        json_path, rgbd::eval::format_report_json(*report, groundtruth_path, estimate_path));
    if (!written) return fail(kExitBadOutput, written.error());
    std::cout << "\nwrote " << json_path << "\n";
  }
  if (!plots_dir.empty()) {
    const auto written =
        rgbd::eval::write_plots(plots_dir, *report, frame_stats ? &*frame_stats : nullptr);
    if (!written) return fail(kExitBadOutput, written.error());
    for (const std::string& path : written->files) std::cout << "wrote " << path << "\n";
    for (const std::string& reason : written->skipped)
      std::cerr << "slam_eval: warning: no plot " << reason << "\n";
  }
  return kExitOk;
}

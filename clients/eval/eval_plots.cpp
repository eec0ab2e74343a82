#include "clients/eval/eval_plots.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "common/file_io.hpp"
#include "common/tum_io.hpp"

namespace rgbd::eval {
namespace {

// Colours of the paper's figures: ground truth dark, estimate blue/red.
constexpr const char* kGroundTruthColor = "#222222";
constexpr const char* kEstimateColor = "#1f77b4";
constexpr const char* kSecondColor = "#d62728";
constexpr const char* kReferenceColor = "#7f7f7f";

std::vector<std::string> split(const std::string& line, char separator) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, separator)) fields.push_back(field);
  if (!line.empty() && line.back() == separator) fields.emplace_back();
  return fields;
}

bool parse_int(const std::string& text, long long min, long long max, long long* value) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (errno != 0 || *end != '\0' || v < min || v > max) return false;
  *value = v;
  return true;
}

bool parse_double(const std::string& text, double* value) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || *end != '\0' || !std::isfinite(v)) return false;
  *value = v;
  return true;
}

double seconds_since(int64_t stamp_ns, int64_t origin_ns) {
  return static_cast<double>(stamp_ns - origin_ns) * 1e-9;
}

PlotSeries series(std::string label, const char* color) {
  PlotSeries s;
  s.label = std::move(label);
  s.color = color;
  return s;
}

// A horizontal reference line (RMSE) across the time range of xs.
PlotSeries level(std::string label, double y, const std::vector<double>& xs) {
  PlotSeries s = series(std::move(label), kReferenceColor);
  s.dashed = true;
  s.stroke_width = 1.0;
  if (xs.empty()) return s;
  const auto [lo, hi] = std::minmax_element(xs.begin(), xs.end());
  s.x = {*lo, *hi};
  s.y = {y, y};
  return s;
}

std::string fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  return buffer;
}

}  // namespace

Result<std::vector<FrameStatsRow>> parse_frame_stats(const std::string& text,
                                                     const std::string& origin) {
  using R = Result<std::vector<FrameStatsRow>>;
  std::vector<FrameStatsRow> rows;
  std::istringstream in(text);
  std::string line;
  size_t line_number = 0;
  bool header_seen = false;
  size_t fields = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();  // files edited on Windows
    if (line.empty()) continue;
    const std::string where = origin + ":" + std::to_string(line_number) + ": ";
    if (!header_seen) {
      if (line != kFrameStatsHeader && line != kFrameStatsHeaderWithoutSharpness)
        return R::failure(where + "expected the header '" + std::string(kFrameStatsHeader) +
                          "' (slam_server --frame-stats), got '" + line + "'");
      header_seen = true;
      fields = line == kFrameStatsHeader ? 10 : 8;
      continue;
    }
    const std::vector<std::string> f = split(line, ',');
    if (f.size() != fields)
      return R::failure(where + "expected " + std::to_string(fields) +
                        " comma-separated fields, got " + std::to_string(f.size()));
    FrameStatsRow row;
    long long seq = 0, tracks = 0, inliers = 0, map = 0, guided = 0, keyframe = 0;
    constexpr long long kMaxCount = std::numeric_limits<int>::max();
    if (!parse_int(f[0], 0, std::numeric_limits<long long>::max(), &seq))
      return R::failure(where + "bad seq '" + f[0] + "'");
    if (!parse_double(f[1], &row.stamp_s)) return R::failure(where + "bad stamp_s '" + f[1] + "'");
    if (f[2].empty()) return R::failure(where + "empty status");
    if (!parse_int(f[3], 0, kMaxCount, &tracks) || !parse_int(f[4], 0, kMaxCount, &inliers) ||
        !parse_int(f[5], 0, kMaxCount, &map) || !parse_int(f[6], 0, kMaxCount, &guided))
      return R::failure(where + "counts must be non-negative integers");
    if (!parse_int(f[7], 0, 1, &keyframe))
      return R::failure(where + "keyframe must be 0 or 1, got '" + f[7] + "'");
    row.seq = static_cast<uint64_t>(seq);
    row.status = f[2];
    row.tracks = static_cast<int>(tracks);
    row.vo_inliers = static_cast<int>(inliers);
    row.map_matches = static_cast<int>(map);
    row.guided_matches = static_cast<int>(guided);
    row.keyframe = keyframe == 1;
    if (fields == 10) {
      long long blurred = 0;
      if (!parse_double(f[8], &row.sharpness) || !(row.sharpness >= 0.0))
        return R::failure(where + "bad sharpness '" + f[8] + "'");
      if (!parse_int(f[9], 0, 1, &blurred))
        return R::failure(where + "blurred must be 0 or 1, got '" + f[9] + "'");
      row.has_sharpness = true;
      row.blurred = blurred == 1;
    }
    rows.push_back(std::move(row));
  }
  if (!header_seen) return R::failure(origin + ": empty, expected the frame-stats header");
  if (rows.empty()) return R::failure(origin + ": no frame rows after the header");
  return rows;
}

Result<std::vector<FrameStatsRow>> read_frame_stats(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Result<std::vector<FrameStatsRow>>::failure("cannot open '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_frame_stats(text.str(), path);
}

int64_t plot_time_origin_ns(const AteResult& ate) {
  int64_t origin = std::numeric_limits<int64_t>::max();
  for (const AtePair& p : ate.pairs) origin = std::min(origin, p.est_stamp_ns);
  return ate.pairs.empty() ? 0 : origin;
}

Figure trajectory_figure(const AteResult& ate) {
  Figure figure;
  figure.title = "Estimated (aligned) vs ground-truth trajectory, " +
                 std::to_string(ate.pairs.size()) + " associated poses";
  // Top view x-y and side view x-z, as in the paper's Fig. 3.
  const std::pair<int, const char*> views[] = {{1, "y [m]"}, {2, "z [m]"}};
  for (const auto& [axis, label] : views) {
    PlotPanel panel;
    panel.title = axis == 1 ? "top view (x-y)" : "side view (x-z)";
    panel.x_label = "x [m]";
    panel.y_label = label;
    panel.equal_aspect = true;
    PlotSeries gt = series("ground truth", kGroundTruthColor);
    PlotSeries est = series("estimate (aligned)", kEstimateColor);
    for (const AtePair& p : ate.pairs) {
      gt.x.push_back(p.p_world_gt.x());
      gt.y.push_back(p.p_world_gt[axis]);
      est.x.push_back(p.p_world_est_aligned.x());
      est.y.push_back(p.p_world_est_aligned[axis]);
    }
    panel.series = {std::move(gt), std::move(est)};
    figure.panels.push_back(std::move(panel));
  }
  return figure;
}

Figure ate_figure(const AteResult& ate) {
  const int64_t origin = plot_time_origin_ns(ate);
  Figure figure;
  figure.title = "Absolute trajectory error (RMSE " + fixed(ate.stats.rmse * 1e3, 1) + " mm, " +
                 std::to_string(ate.pairs.size()) + " pairs)";
  figure.panel_width = 900;
  PlotPanel panel;
  panel.x_label = "time [s]";
  panel.y_label = "ATE [mm]";
  panel.y_from_zero = true;
  PlotSeries error = series("ATE", kEstimateColor);
  for (const AtePair& p : ate.pairs) {
    error.x.push_back(seconds_since(p.est_stamp_ns, origin));
    error.y.push_back(p.error_m * 1e3);
  }
  PlotSeries rmse = level("RMSE", ate.stats.rmse * 1e3, error.x);
  panel.series = {std::move(error), std::move(rmse)};
  figure.panels.push_back(std::move(panel));
  return figure;
}

Figure rpe_figure(const RpeResult& rpe, int64_t origin_ns) {
  Figure figure;
  figure.title = "Relative pose error per frame (" + std::to_string(rpe.pairs.size()) + " pairs)";
  PlotPanel trans;
  trans.title = "translational (RMSE " + fixed(rpe.trans_m.rmse * 1e3, 2) + " mm)";
  trans.x_label = "time [s]";
  trans.y_label = "RPE [mm]";
  trans.y_from_zero = true;
  PlotPanel rot;
  rot.title = "rotational (RMSE " + fixed(rpe.rot_deg.rmse, 3) + " deg)";
  rot.x_label = "time [s]";
  rot.y_label = "RPE [deg]";
  rot.y_from_zero = true;
  PlotSeries t = series("translational", kEstimateColor);
  PlotSeries r = series("rotational", kSecondColor);
  for (const RpePair& p : rpe.pairs) {
    const double time = seconds_since(p.est_stamp_0_ns, origin_ns);
    t.x.push_back(time);
    t.y.push_back(p.trans_error_m * 1e3);
    r.x.push_back(time);
    r.y.push_back(p.rot_error_deg);
  }
  PlotSeries t_rmse = level("RMSE", rpe.trans_m.rmse * 1e3, t.x);
  PlotSeries r_rmse = level("RMSE", rpe.rot_deg.rmse, r.x);
  trans.series = {std::move(t), std::move(t_rmse)};
  rot.series = {std::move(r), std::move(r_rmse)};
  figure.panels = {std::move(trans), std::move(rot)};
  return figure;
}

Figure frame_stats_figure(const std::vector<FrameStatsRow>& rows, int64_t origin_ns) {
  Figure figure;
  size_t keyframes = 0;
  for (const FrameStatsRow& row : rows) keyframes += row.keyframe ? 1 : 0;
  figure.title = "Matched map features and VO inliers per frame (" + std::to_string(rows.size()) +
                 " frames, " + std::to_string(keyframes) + " keyframes)";
  figure.panel_width = 900;
  PlotPanel panel;
  panel.x_label = "time [s]";
  panel.y_label = "features";
  panel.y_from_zero = true;
  PlotSeries map = series("map matches", kEstimateColor);
  PlotSeries inliers = series("VO inliers", kSecondColor);
  const double origin_s = static_cast<double>(origin_ns) * 1e-9;
  for (const FrameStatsRow& row : rows) {
    map.x.push_back(row.stamp_s - origin_s);
    map.y.push_back(row.map_matches);
    inliers.x.push_back(row.stamp_s - origin_s);
    inliers.y.push_back(row.vo_inliers);
  }
  panel.series = {std::move(map), std::move(inliers)};
  figure.panels.push_back(std::move(panel));
  // The focus score the blur gate judges (paper section 4: blur from the
  // gait is what makes the map matches drop).
  if (std::all_of(rows.begin(), rows.end(),
                  [](const FrameStatsRow& r) { return r.has_sharpness; })) {
    size_t blurred = 0;
    PlotPanel focus;
    focus.x_label = "time [s]";
    focus.y_label = "sharpness";
    focus.y_from_zero = true;
    PlotSeries sharpness = series("sharpness", kEstimateColor);
    for (const FrameStatsRow& row : rows) {
      blurred += row.blurred ? 1 : 0;
      sharpness.x.push_back(row.stamp_s - origin_s);
      sharpness.y.push_back(row.sharpness);
    }
    focus.title = "sharpness per frame (" + std::to_string(blurred) + " frames blurred)";
    focus.series = {std::move(sharpness)};
    figure.panels.push_back(std::move(focus));
  }
  return figure;
}

Result<WrittenPlots> write_plots(const std::string& directory, const EvaluationReport& report,
                                 const std::vector<FrameStatsRow>* frame_stats) {
  using R = Result<WrittenPlots>;
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  if (ec)
    return R::failure("cannot create the plot directory '" + directory + "': " + ec.message());
  if (!std::filesystem::is_directory(directory, ec))
    return R::failure("'" + directory + "' is not a directory");

  WrittenPlots written;
  const auto write = [&](const std::string& name, const Figure& figure) -> Status {
    const std::string path = (std::filesystem::path(directory) / name).string();
    const Status status = write_file_atomically(path, render_svg(figure));
    if (!status) return Status::failure("cannot write plot '" + path + "': " + status.error());
    written.files.push_back(path);
    return Status::success();
  };
  const int64_t origin = plot_time_origin_ns(report.ate);
  if (Status s = write("trajectory.svg", trajectory_figure(report.ate)); !s)
    return R::failure(s.error());
  if (Status s = write("ate.svg", ate_figure(report.ate)); !s) return R::failure(s.error());
  if (report.rpe_per_frame) {
    if (Status s = write("rpe.svg", rpe_figure(*report.rpe_per_frame, origin)); !s)
      return R::failure(s.error());
  } else {
    written.skipped.push_back("rpe.svg: " + report.rpe_per_frame_error);
  }
  if (frame_stats) {
    if (Status s = write("map_matches.svg", frame_stats_figure(*frame_stats, origin)); !s)
      return R::failure(s.error());
  }
  return written;
}

}  // namespace rgbd::eval

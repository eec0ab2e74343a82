#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "clients/eval/svg_plot.hpp"
#include "clients/eval/trajectory_eval.hpp"
#include "common/result.hpp"

// The evaluation figures of the PUT RGB-D SLAM paper (trajectory vs ground
// truth, ATE along the trajectory, RPE per frame, matched map features per
// frame), built from slam_eval's results and slam_server --frame-stats.
namespace rgbd::eval {

// One line of slam_server --frame-stats.
struct FrameStatsRow {
  uint64_t seq = 0;
  double stamp_s = 0.0;
  std::string status;
  int tracks = 0;
  int vo_inliers = 0;
  int map_matches = 0;
  int guided_matches = 0;
  bool keyframe = false;
  bool has_sharpness = false;  // files before the blur gate have no sharpness columns
  double sharpness = 0.0;
  bool blurred = false;
};

inline constexpr const char* kFrameStatsHeader =
    "seq,stamp_s,status,tracks,vo_inliers,map_matches,guided_matches,keyframe,sharpness,blurred";
// The header of files written before the blur gate (still read).
inline constexpr const char* kFrameStatsHeaderWithoutSharpness =
    "seq,stamp_s,status,tracks,vo_inliers,map_matches,guided_matches,keyframe";

// Parses --frame-stats CSV text: the header line, then one row per frame.
// origin names the text in errors ("file.csv:3: ..."). Fails on any
// malformed line and when there is no row.
Result<std::vector<FrameStatsRow>> parse_frame_stats(const std::string& text,
                                                     const std::string& origin);
Result<std::vector<FrameStatsRow>> read_frame_stats(const std::string& path);

// Times on every figure are seconds since this stamp (the first estimate
// stamp that associates), so the figures of one run line up.
int64_t plot_time_origin_ns(const AteResult& ate);

Figure trajectory_figure(const AteResult& ate);
Figure ate_figure(const AteResult& ate);
Figure rpe_figure(const RpeResult& rpe, int64_t origin_ns);
Figure frame_stats_figure(const std::vector<FrameStatsRow>& rows, int64_t origin_ns);

struct WrittenPlots {
  std::vector<std::string> files;    // paths written
  std::vector<std::string> skipped;  // figures left out, with the reason
};

// Writes trajectory.svg, ate.svg, rpe.svg and, with frame_stats,
// map_matches.svg into directory (created if missing), each atomically.
Result<WrittenPlots> write_plots(const std::string& directory, const EvaluationReport& report,
                                 const std::vector<FrameStatsRow>* frame_stats);

}  // namespace rgbd::eval

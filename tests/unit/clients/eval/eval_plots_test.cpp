// The SVG writer and the evaluation figures: well-formed XML, escaped text,
// one polyline point per associated pose, frame-stats CSV parsing, and the
// figures of the real fr1_xyz reference estimate.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "clients/eval/eval_plots.hpp"
#include "clients/eval/svg_plot.hpp"
#include "common/tum_io.hpp"
#include "tests/test_data.hpp"
#include "tests/unit/clients/eval/xml_check.hpp"

namespace {

using rgbd::eval::Figure;
using rgbd::eval::PlotPanel;
using rgbd::eval::PlotSeries;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Points of the polyline whose data-label is label; -1 when there is none.
int polyline_points(const std::string& svg, const std::string& label) {
  const std::string marker = "class=\"series\" data-label=\"" + label + "\"";
  const size_t at = svg.find(marker);
  if (at == std::string::npos) return -1;
  const size_t start = svg.find("points=\"", at);
  if (start == std::string::npos) return -1;
  const size_t end = svg.find('"', start + 8);
  const std::string points = svg.substr(start + 8, end - start - 8);
  if (points.empty()) return 0;
  int count = 1;
  for (char c : points) count += c == ' ' ? 1 : 0;
  return count;
}

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

void expect_well_formed(const std::string& svg, const std::string& name) {
  EXPECT_EQ(rgbd::test::xml_problem(svg), "") << name;
}

// A real XML parser's verdict too, where python3 exists.
void expect_python_parses(const std::vector<std::string>& paths) {
  const int parsed = rgbd::test::python_xml_parse(paths);
  if (parsed < 0) {
    std::printf("python3 absent: only the built-in XML check ran\n");
    return;
  }
  EXPECT_EQ(parsed, 0) << "xml.dom.minidom rejects one of " << paths.size() << " files";
}

rgbd::Trajectory line_trajectory(int count, double dy) {
  rgbd::Trajectory t;
  for (int i = 0; i < count; ++i) {
    rgbd::StampedPose p;
    p.stamp_ns = 1'000'000'000 + i * 33'000'000LL;
    p.T_world_cam.translation() = Eigen::Vector3d(0.01 * i, dy + 0.002 * std::sin(i), 0.001 * i);
    t.push_back(p);
  }
  return t;
}

TEST(SvgPlot, EscapesXmlSpecialCharacters) {
  EXPECT_EQ(rgbd::eval::escape_xml("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
  EXPECT_EQ(rgbd::eval::escape_xml("plain 1.5 mm"), "plain 1.5 mm");
  EXPECT_EQ(rgbd::eval::escape_xml(std::string("bell\x07")), "bell ");
}

TEST(SvgPlot, NiceTicksCoverTheRangeWithRoundSteps) {
  const std::vector<double> t = rgbd::eval::nice_ticks(0.013, 0.87, 6);
  ASSERT_GE(t.size(), 2u);
  EXPECT_LE(t.front(), 0.013);
  EXPECT_GE(t.back(), 0.87 - 1e-12);
  EXPECT_NEAR(t[1] - t[0], 0.2, 1e-12);
  EXPECT_GE(rgbd::eval::nice_ticks(5.0, 5.0).size(), 2u);  // degenerate range
  EXPECT_GE(rgbd::eval::nice_ticks(NAN, 1.0).size(), 2u);
}

TEST(SvgPlot, WritesWellFormedXmlWithEscapedText) {
  Figure figure;
  figure.title = "A <title> & \"quotes\" 'too'";
  PlotPanel panel;
  panel.title = "panel <1>";
  panel.x_label = "x & y";
  panel.y_label = "<unit>";
  PlotSeries s;
  s.label = "series <&>";
  s.x = {0.0, 1.0, 2.0, 3.0};
  s.y = {1.0, NAN, 3.0, 2.0};
  panel.series.push_back(s);
  figure.panels = {panel, panel};
  const std::string svg = rgbd::eval::render_svg(figure);
  expect_well_formed(svg, "escaped.svg");
  const std::string path = ::testing::TempDir() + "/eval_plots_escaped.svg";
  std::ofstream(path) << svg;
  expect_python_parses({path});
  EXPECT_EQ(svg.find("<title>"), std::string::npos);
  EXPECT_NE(svg.find("A &lt;title&gt; &amp; &quot;quotes&quot; &apos;too&apos;"),
            std::string::npos);
  EXPECT_EQ(polyline_points(svg, "series &lt;&amp;&gt;"), 3);  // the NaN point is skipped
  EXPECT_EQ(count_of(svg, "<polyline"), 2);
  EXPECT_EQ(count_of(svg, "class=\"legend\""), 2);
}

TEST(SvgPlot, EmptyAndFlatSeriesStillRender) {
  Figure figure;
  PlotPanel panel;
  PlotSeries flat;
  flat.label = "flat";
  flat.x = {1.0, 1.0};
  flat.y = {2.0, 2.0};
  panel.series = {PlotSeries{}, flat};
  figure.panels = {panel};
  const std::string svg = rgbd::eval::render_svg(figure);
  expect_well_formed(svg, "flat.svg");
  EXPECT_EQ(svg.find("nan"), std::string::npos);
  EXPECT_EQ(svg.find("inf"), std::string::npos);
}

TEST(XmlCheck, RejectsBrokenDocuments) {
  EXPECT_NE(rgbd::test::xml_problem("<a><b></a></b>"), "");
  EXPECT_NE(rgbd::test::xml_problem("<a>"), "");
  EXPECT_NE(rgbd::test::xml_problem("<a x=1/>"), "");
  EXPECT_NE(rgbd::test::xml_problem("<a>&nbsp;</a>"), "");
  EXPECT_NE(rgbd::test::xml_problem("<a/><b/>"), "");
  EXPECT_EQ(rgbd::test::xml_problem("<?xml version=\"1.0\"?>\n<a x='1'><b/>t &amp; u</a>\n"), "");
}

TEST(EvalPlots, OnePolylinePointPerAssociatedPose) {
  const rgbd::Trajectory gt = line_trajectory(40, 0.0);
  rgbd::Trajectory est = line_trajectory(40, 0.5);
  est.resize(31);  // fewer estimate poses: the count follows the association
  const auto ate = rgbd::eval::evaluate_ate(gt, est);
  ASSERT_TRUE(ate) << ate.error();
  ASSERT_EQ(ate->pairs.size(), 31u);
  const std::string trajectory = rgbd::eval::render_svg(rgbd::eval::trajectory_figure(*ate));
  expect_well_formed(trajectory, "line_trajectory.svg");
  EXPECT_EQ(count_of(trajectory, "data-label=\"estimate (aligned)\""), 2);  // two views
  EXPECT_EQ(polyline_points(trajectory, "estimate (aligned)"), 31);
  EXPECT_EQ(polyline_points(trajectory, "ground truth"), 31);
  const std::string ate_svg = rgbd::eval::render_svg(rgbd::eval::ate_figure(*ate));
  expect_well_formed(ate_svg, "line_ate.svg");
  EXPECT_EQ(polyline_points(ate_svg, "ATE"), 31);
}

TEST(FrameStats, ParsesSlamServerOutput) {
  const auto rows =
      rgbd::eval::parse_frame_stats(std::string(rgbd::eval::kFrameStatsHeader) +
                                        "\n0,1305031102.175304,initialized,0,0,0,0,1,812.5,0\r\n"
                                        "1,1305031102.211214,tracking,480,312,205,0,0,96.25,1\n\n",
                                    "stats.csv");
  ASSERT_TRUE(rows) << rows.error();
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_EQ((*rows)[1].seq, 1u);
  EXPECT_DOUBLE_EQ((*rows)[1].stamp_s, 1305031102.211214);
  EXPECT_EQ((*rows)[1].status, "tracking");
  EXPECT_EQ((*rows)[1].tracks, 480);
  EXPECT_EQ((*rows)[1].vo_inliers, 312);
  EXPECT_EQ((*rows)[1].map_matches, 205);
  EXPECT_TRUE((*rows)[0].keyframe);
  EXPECT_FALSE((*rows)[1].keyframe);
  EXPECT_DOUBLE_EQ((*rows)[0].sharpness, 812.5);
  EXPECT_FALSE((*rows)[0].blurred);
  EXPECT_TRUE((*rows)[1].blurred);

  // Files from before the blur gate have no sharpness columns.
  const auto old =
      rgbd::eval::parse_frame_stats(std::string(rgbd::eval::kFrameStatsHeaderWithoutSharpness) +
                                        "\n1,1305031102.211214,tracking,480,312,205,0,0\n",
                                    "old.csv");
  ASSERT_TRUE(old) << old.error();
  EXPECT_EQ((*old)[0].map_matches, 205);
  EXPECT_FALSE((*old)[0].has_sharpness);
}

TEST(FrameStats, RejectsMalformedInputWithTheLine) {
  const std::string header = std::string(rgbd::eval::kFrameStatsHeader) + "\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "empty"},
      {header, "no frame rows"},
      {"seq,stamp\n0,1\n", ":1:"},
      {header + "0,1.0,tracking,1,2,3\n", ":2: expected 10"},
      {header + "0,1.0,tracking,1,2,3,4,1,-5,0\n", "bad sharpness"},
      {header + "0,1.0,tracking,1,2,3,4,1,5,2\n", "blurred must be"},
      {header + "0,1.0,tracking,1,2,3,4,1,5,0\nx,1.0,tracking,1,2,3,4,0,5,0\n", ":3: bad seq"},
      {header + "0,abc,tracking,1,2,3,4,1,5,0\n", "bad stamp_s"},
      {header + "0,1.0,tracking,-1,2,3,4,1,5,0\n", "non-negative"},
      {header + "0,1.0,tracking,1,2,3,4,2,5,0\n", "keyframe"},
      {header + "0,1.0,,1,2,3,4,1,5,0\n", "empty status"},
  };
  for (const auto& [text, expected] : cases) {
    const auto rows = rgbd::eval::parse_frame_stats(text, "stats.csv");
    ASSERT_FALSE(rows) << text;
    EXPECT_NE(rows.error().find(expected), std::string::npos) << rows.error();
  }
  EXPECT_FALSE(rgbd::eval::read_frame_stats(::testing::TempDir() + "/eval_plots_missing.csv"));
}

TEST(EvalPlots, WritesThePlotsOfTheFr1ReferenceEstimate) {
  const std::string gt_rel = "rgbd_dataset_freiburg1_xyz/groundtruth.txt";
  const std::string est_rel = "reference_trajectories/freiburg1_xyz-rgbdslam_window200.txt";
  RGBD_REQUIRE_DATA(gt_rel);
  RGBD_REQUIRE_DATA(est_rel);
  const auto gt = rgbd::read_trajectory(rgbd::test::data_path(gt_rel));
  const auto est = rgbd::read_trajectory(rgbd::test::data_path(est_rel));
  ASSERT_TRUE(gt) << gt.error();
  ASSERT_TRUE(est) << est.error();
  const auto report = rgbd::eval::evaluate(*gt, *est);
  ASSERT_TRUE(report) << report.error();
  ASSERT_EQ(report->ate.pairs.size(), 192u);  // the benchmark script's count
  ASSERT_TRUE(report->rpe_per_frame);

  // One row per estimate pose, as slam_server --frame-stats would write.
  std::vector<rgbd::eval::FrameStatsRow> stats;
  for (size_t i = 0; i < est->size(); ++i) {
    rgbd::eval::FrameStatsRow row;
    row.seq = i;
    row.stamp_s = static_cast<double>((*est)[i].stamp_ns) * 1e-9;
    row.status = "tracking";
    row.map_matches = 100 + static_cast<int>(i % 50);
    row.vo_inliers = 200 - static_cast<int>(i % 30);
    row.keyframe = i % 10 == 0;
    stats.push_back(row);
  }
  const std::string dir = ::testing::TempDir() + "/eval_plots_fr1";
  std::filesystem::remove_all(dir);
  const auto written = rgbd::eval::write_plots(dir, *report, &stats);
  ASSERT_TRUE(written) << written.error();
  EXPECT_EQ(written->files.size(), 4u);
  EXPECT_TRUE(written->skipped.empty());
  std::vector<std::string> paths;
  for (const char* name : {"trajectory.svg", "ate.svg", "rpe.svg", "map_matches.svg"}) {
    const std::string svg = read_text(dir + "/" + name);
    ASSERT_FALSE(svg.empty()) << name;
    expect_well_formed(svg, name);
    paths.push_back(dir + "/" + name);
  }
  expect_python_parses(paths);
  const std::string trajectory = read_text(dir + "/trajectory.svg");
  EXPECT_EQ(polyline_points(trajectory, "estimate (aligned)"), 192);
  EXPECT_EQ(polyline_points(trajectory, "ground truth"), 192);
  EXPECT_NE(trajectory.find("top view (x-y)"), std::string::npos);
  EXPECT_NE(trajectory.find("side view (x-z)"), std::string::npos);
  const std::string ate = read_text(dir + "/ate.svg");
  EXPECT_EQ(polyline_points(ate, "ATE"), 192);
  EXPECT_NE(ate.find("RMSE 13.6 mm"), std::string::npos);
  const std::string rpe = read_text(dir + "/rpe.svg");
  EXPECT_EQ(polyline_points(rpe, "translational"),
            static_cast<int>(report->rpe_per_frame->pairs.size()));
  EXPECT_EQ(polyline_points(rpe, "rotational"),
            static_cast<int>(report->rpe_per_frame->pairs.size()));
  const std::string matches = read_text(dir + "/map_matches.svg");
  EXPECT_EQ(polyline_points(matches, "map matches"), static_cast<int>(stats.size()));
  EXPECT_EQ(polyline_points(matches, "VO inliers"), static_cast<int>(stats.size()));
}

TEST(EvalPlots, FailsClearlyWhenTheDirectoryCannotBeCreated) {
  const std::string file = ::testing::TempDir() + "/eval_plots_a_file";
  std::ofstream(file) << "not a directory\n";
  const auto ate = rgbd::eval::evaluate(line_trajectory(10, 0.0), line_trajectory(10, 0.1));
  ASSERT_TRUE(ate) << ate.error();
  const auto written = rgbd::eval::write_plots(file + "/plots", *ate, nullptr);
  ASSERT_FALSE(written);
  EXPECT_NE(written.error().find("eval_plots_a_file"), std::string::npos) << written.error();
}

}  // namespace

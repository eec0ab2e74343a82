#pragma once

#include <string>
#include <vector>

// A minimal SVG line-plot writer for the evaluation figures: no dependency
// beyond the standard library, so slam_eval can draw on any machine the
// project builds on. Output is a complete, standalone SVG 1.1 document.
namespace rgbd::eval {

struct PlotSeries {
  std::string label;  // shown in the legend; empty: not in the legend
  std::vector<double> x;
  std::vector<double> y;  // same length as x; non-finite points are skipped
  std::string color = "#1f77b4";
  double stroke_width = 1.5;
  bool dashed = false;
};

struct PlotPanel {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<PlotSeries> series;
  // Same metres per pixel on both axes, so trajectory shapes are not distorted.
  bool equal_aspect = false;
  // Include y = 0 in the range: error plots read wrong with a floating baseline.
  bool y_from_zero = false;
};

struct Figure {
  std::string title;
  std::vector<PlotPanel> panels;  // laid out left to right
  int panel_width = 560;
  int panel_height = 420;
};

// Text with &, <, >, " and ' replaced by entities, safe in elements and attributes.
std::string escape_xml(const std::string& text);

// Round tick positions ("nice numbers": 1, 2, 5 times a power of ten) covering
// [lo, hi] with about target_count ticks. Always at least two ticks.
std::vector<double> nice_ticks(double lo, double hi, int target_count = 6);

// The SVG document of a figure. Every series becomes one <polyline> with one
// point per finite (x, y) pair and a class="series" attribute, so tests and
// scripts can find the data again.
std::string render_svg(const Figure& figure);

}  // namespace rgbd::eval

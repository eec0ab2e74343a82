#include "clients/eval/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace rgbd::eval {
namespace {

constexpr int kFigureTitleHeight = 36;
constexpr double kMarginLeft = 72.0;  // room for tick labels and the rotated y label
constexpr double kMarginRight = 16.0;
constexpr double kMarginTop = 30.0;
constexpr double kMarginBottom = 52.0;

std::string number(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value);
  std::string text = buffer;
  // "-0" and "-0.00" are what printf gives for tiny negative ticks.
  if (text.front() == '-' && text.find_first_not_of("-0.") == std::string::npos) text.erase(0, 1);
  return text;
}

// Pixel coordinates keep two decimals: enough for any screen, small files.
std::string coord(double value) {
  return number(value, 2);
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool valid() const { return lo <= hi; }
};

// A degenerate or empty range gets a width, so scaling never divides by zero.
void widen(Range* r) {
  if (!r->valid()) {
    r->lo = 0.0;
    r->hi = 1.0;
  } else if (r->hi - r->lo < 1e-12) {
    const double pad = std::max(std::abs(r->lo) * 0.05, 1e-3);
    r->lo -= pad;
    r->hi += pad;
  }
}

int decimals_for(double step) {
  if (!(step > 0.0)) return 0;
  return std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
}

void render_panel(std::ostringstream& out, const PlotPanel& panel, double left, double top,
                  double width, double height) {
  const double plot_w = width - kMarginLeft - kMarginRight;
  const double plot_h = height - kMarginTop - kMarginBottom;
  const double x0 = left + kMarginLeft;
  const double y0 = top + kMarginTop;

  Range rx, ry;
  for (const PlotSeries& s : panel.series) {
    const size_t n = std::min(s.x.size(), s.y.size());
    for (size_t i = 0; i < n; ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      rx.add(s.x[i]);
      ry.add(s.y[i]);
    }
  }
  if (panel.y_from_zero && ry.valid()) ry.lo = std::min(ry.lo, 0.0);
  widen(&rx);
  widen(&ry);
  if (panel.equal_aspect) {
    // Grow the tighter axis around its centre until both have one scale.
    const double scale = std::max((rx.hi - rx.lo) / plot_w, (ry.hi - ry.lo) / plot_h);
    const double cx = 0.5 * (rx.lo + rx.hi), cy = 0.5 * (ry.lo + ry.hi);
    rx.lo = cx - 0.5 * scale * plot_w;
    rx.hi = cx + 0.5 * scale * plot_w;
    ry.lo = cy - 0.5 * scale * plot_h;
    ry.hi = cy + 0.5 * scale * plot_h;
  }
  const std::vector<double> xt = nice_ticks(rx.lo, rx.hi, 6);
  const std::vector<double> yt = nice_ticks(ry.lo, ry.hi, 6);
  if (!panel.equal_aspect) {
    // Axes end on ticks, which reads better than data-tight limits.
    rx.lo = std::min(rx.lo, xt.front());
    rx.hi = std::max(rx.hi, xt.back());
    ry.lo = std::min(ry.lo, yt.front());
    ry.hi = std::max(ry.hi, yt.back());
  }
  const auto px = [&](double x) { return x0 + (x - rx.lo) / (rx.hi - rx.lo) * plot_w; };
  const auto py = [&](double y) { return y0 + plot_h - (y - ry.lo) / (ry.hi - ry.lo) * plot_h; };

  out << "<g class=\"panel\">\n";
  if (!panel.title.empty())
    out << "<text x=\"" << coord(x0 + plot_w / 2) << "\" y=\"" << coord(top + 20)
        << "\" text-anchor=\"middle\" font-size=\"14\">" << escape_xml(panel.title) << "</text>\n";
  out << "<rect x=\"" << coord(x0) << "\" y=\"" << coord(y0) << "\" width=\"" << coord(plot_w)
      << "\" height=\"" << coord(plot_h) << "\" fill=\"white\" stroke=\"black\"/>\n";

  const int xd = decimals_for(xt.size() > 1 ? xt[1] - xt[0] : 0.0);
  const int yd = decimals_for(yt.size() > 1 ? yt[1] - yt[0] : 0.0);
  for (double t : xt) {
    if (t < rx.lo - 1e-12 || t > rx.hi + 1e-12) continue;
    const std::string x = coord(px(t));
    out << "<line x1=\"" << x << "\" y1=\"" << coord(y0) << "\" x2=\"" << x << "\" y2=\""
        << coord(y0 + plot_h) << "\" stroke=\"#dddddd\"/>\n"
        << "<line x1=\"" << x << "\" y1=\"" << coord(y0 + plot_h) << "\" x2=\"" << x << "\" y2=\""
        << coord(y0 + plot_h + 5) << "\" stroke=\"black\"/>\n"
        << "<text x=\"" << x << "\" y=\"" << coord(y0 + plot_h + 18)
        << "\" text-anchor=\"middle\" font-size=\"11\">" << number(t, xd) << "</text>\n";
  }
  for (double t : yt) {
    if (t < ry.lo - 1e-12 || t > ry.hi + 1e-12) continue;
    const std::string y = coord(py(t));
    out << "<line x1=\"" << coord(x0) << "\" y1=\"" << y << "\" x2=\"" << coord(x0 + plot_w)
        << "\" y2=\"" << y << "\" stroke=\"#dddddd\"/>\n"
        << "<line x1=\"" << coord(x0 - 5) << "\" y1=\"" << y << "\" x2=\"" << coord(x0)
        << "\" y2=\"" << y << "\" stroke=\"black\"/>\n"
        << "<text x=\"" << coord(x0 - 8) << "\" y=\"" << coord(py(t) + 4)
        << "\" text-anchor=\"end\" font-size=\"11\">" << number(t, yd) << "</text>\n";
  }
  if (!panel.x_label.empty())
    out << "<text x=\"" << coord(x0 + plot_w / 2) << "\" y=\"" << coord(top + height - 12)
        << "\" text-anchor=\"middle\" font-size=\"12\">" << escape_xml(panel.x_label)
        << "</text>\n";
  if (!panel.y_label.empty()) {
    const double lx = left + 16, ly = y0 + plot_h / 2;
    out << "<text x=\"" << coord(lx) << "\" y=\"" << coord(ly) << "\" transform=\"rotate(-90 "
        << coord(lx) << " " << coord(ly) << ")\" text-anchor=\"middle\" font-size=\"12\">"
        << escape_xml(panel.y_label) << "</text>\n";
  }

  for (const PlotSeries& s : panel.series) {
    out << "<polyline class=\"series\" data-label=\"" << escape_xml(s.label)
        << "\" fill=\"none\" stroke=\"" << escape_xml(s.color) << "\" stroke-width=\""
        << number(s.stroke_width, 2) << "\"" << (s.dashed ? " stroke-dasharray=\"6 3\"" : "")
        << " points=\"";
    const size_t n = std::min(s.x.size(), s.y.size());
    bool first = true;
    for (size_t i = 0; i < n; ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      out << (first ? "" : " ") << coord(px(s.x[i])) << "," << coord(py(s.y[i]));
      first = false;
    }
    out << "\"/>\n";
  }

  // Legend in the top-right corner of the plot area, on a white box so grid
  // lines and data do not run through the text.
  std::vector<const PlotSeries*> listed;
  for (const PlotSeries& s : panel.series)
    if (!s.label.empty()) listed.push_back(&s);
  if (!listed.empty()) {
    size_t longest = 0;
    for (const PlotSeries* s : listed) longest = std::max(longest, s->label.size());
    const double box_w = 36.0 + 6.5 * static_cast<double>(longest);
    const double box_h = 8.0 + 16.0 * static_cast<double>(listed.size());
    const double bx = x0 + plot_w - box_w - 6, by = y0 + 6;
    out << "<g class=\"legend\">\n<rect x=\"" << coord(bx) << "\" y=\"" << coord(by)
        << "\" width=\"" << coord(box_w) << "\" height=\"" << coord(box_h)
        << "\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#999999\"/>\n";
    for (size_t i = 0; i < listed.size(); ++i) {
      const double ly = by + 12 + 16.0 * static_cast<double>(i);
      out << "<line x1=\"" << coord(bx + 6) << "\" y1=\"" << coord(ly) << "\" x2=\""
          << coord(bx + 26) << "\" y2=\"" << coord(ly) << "\" stroke=\""
          << escape_xml(listed[i]->color) << "\" stroke-width=\"2\""
          << (listed[i]->dashed ? " stroke-dasharray=\"6 3\"" : "") << "/>\n"
          << "<text x=\"" << coord(bx + 30) << "\" y=\"" << coord(ly + 4) << "\" font-size=\"11\">"
          << escape_xml(listed[i]->label) << "</text>\n";
    }
    out << "</g>\n";
  }
  out << "</g>\n";
}

}  // namespace

std::string escape_xml(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        // XML 1.0 forbids most control characters even as references.
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n' && c != '\r')
          out += ' ';
        else
          out += c;
    }
  }
  return out;
}

std::vector<double> nice_ticks(double lo, double hi, int target_count) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {0.0, 1.0};
  if (lo > hi) std::swap(lo, hi);
  if (hi - lo < 1e-12) {
    const double pad = std::max(std::abs(lo) * 0.05, 1e-3);
    lo -= pad;
    hi += pad;
  }
  target_count = std::max(target_count, 2);
  const double raw = (hi - lo) / static_cast<double>(target_count - 1);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double fraction = raw / magnitude;
  const double nice = fraction < 1.5 ? 1.0 : fraction < 3.0 ? 2.0 : fraction < 7.0 ? 5.0 : 10.0;
  const double step = nice * magnitude;
  std::vector<double> ticks;
  const double first = std::floor(lo / step + 1e-9) * step;
  for (int i = 0; i < 1000; ++i) {
    const double t = first + step * static_cast<double>(i);
    ticks.push_back(std::abs(t) < step * 1e-9 ? 0.0 : t);
    if (t >= hi - step * 1e-9) break;
  }
  if (ticks.size() < 2) ticks.push_back(ticks.back() + step);
  return ticks;
}

std::string render_svg(const Figure& figure) {
  const size_t panels = std::max<size_t>(figure.panels.size(), 1);
  const int width = figure.panel_width * static_cast<int>(panels);
  const int top = figure.title.empty() ? 0 : kFigureTitleHeight;
  const int height = figure.panel_height + top;
  std::ostringstream out;
  out << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" << width
      << "\" height=\"" << height << "\" viewBox=\"0 0 " << width << " " << height
      << "\" font-family=\"sans-serif\">\n"
      << "<rect x=\"0\" y=\"0\" width=\"" << width << "\" height=\"" << height
      << "\" fill=\"white\"/>\n";
  if (!figure.title.empty())
    out << "<text x=\"" << width / 2 << "\" y=\"24\" text-anchor=\"middle\" font-size=\"16\" "
        << "font-weight=\"bold\">" << escape_xml(figure.title) << "</text>\n";
  for (size_t i = 0; i < figure.panels.size(); ++i)
    render_panel(out, figure.panels[i],
                 static_cast<double>(figure.panel_width * static_cast<int>(i)), top,
                 figure.panel_width, figure.panel_height);
  out << "</svg>\n";
  return out.str();
}

}  // namespace rgbd::eval

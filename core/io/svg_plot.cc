#include "core/util/atomic_file.h"
#include "core/io/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/util/error.h"

namespace vical {
namespace {

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

std::string Number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

}  // namespace

void WriteSvgPlot(const std::string& path, const std::vector<PlotSeries>& series, const PlotOptions& o) {
  auto tx = [&](double v) { return o.log_x ? std::log10(v) : v; };
  auto ty = [&](double v) { return o.log_y ? std::log10(v) : v; };
  auto usable = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (!o.log_x || x > 0) && (!o.log_y || y > 0);
  };
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (usable(s.x[i], s.y[i])) {
        x0 = std::min(x0, tx(s.x[i])), x1 = std::max(x1, tx(s.x[i]));
        y0 = std::min(y0, ty(s.y[i])), y1 = std::max(y1, ty(s.y[i]));
      }
  if (!(x1 >= x0)) x0 = 0, x1 = 1;
  if (!(y1 >= y0)) y0 = 0, y1 = 1;
  if (x1 == x0) x1 = x0 + 1;
  if (y1 == y0) y0 -= 0.5, y1 += 0.5;
  const double pad = 0.04 * (y1 - y0);
  y0 -= pad, y1 += pad;
  const int L = 70, R = 160, T = 30, B = 45;
  const double W = o.width - L - R, H = o.height - T - B;
  auto px = [&](double v) { return L + (tx(v) - x0) / (x1 - x0) * W; };
  auto py = [&](double v) { return T + (1.0 - (ty(v) - y0) / (y1 - y0)) * H; };

  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << o.width << "\" height=\"" << o.height
      << "\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << L << "\" y=\"18\" font-size=\"13\">" << Escape(o.title) << "</text>\n";
  svg << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << W << "\" height=\"" << H
      << "\" fill=\"none\" stroke=\"#444\"/>\n";
  for (int k = 0; k <= 4; ++k) {
    const double fx = x0 + (x1 - x0) * k / 4, fy = y0 + (y1 - y0) * k / 4;
    const double X = L + W * k / 4, Y = T + H * (1 - k / 4.0);
    svg << "<line x1=\"" << X << "\" y1=\"" << T << "\" x2=\"" << X << "\" y2=\"" << T + H
        << "\" stroke=\"#ddd\"/><text x=\"" << X << "\" y=\"" << T + H + 14 << "\" text-anchor=\"middle\">"
        << Number(o.log_x ? std::pow(10, fx) : fx) << "</text>\n";
    svg << "<line x1=\"" << L << "\" y1=\"" << Y << "\" x2=\"" << L + W << "\" y2=\"" << Y
        << "\" stroke=\"#ddd\"/><text x=\"" << L - 4 << "\" y=\"" << Y + 4 << "\" text-anchor=\"end\">"
        << Number(o.log_y ? std::pow(10, fy) : fy) << "</text>\n";
  }
  svg << "<text x=\"" << L + W / 2 << "\" y=\"" << o.height - 8 << "\" text-anchor=\"middle\">" << Escape(o.x_label)
      << "</text>\n<text transform=\"translate(14," << T + H / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
      << Escape(o.y_label) << "</text>\n";
  int row = 0;
  for (const auto& s : series) {
    svg << "<polyline fill=\"none\" stroke=\"" << s.color << "\" stroke-width=\"1\" points=\"";
    double prev_y = NAN;
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!usable(s.x[i], s.y[i])) continue;
      if (s.steps && std::isfinite(prev_y)) svg << px(s.x[i]) << "," << prev_y << " ";
      prev_y = py(s.y[i]);
      svg << px(s.x[i]) << "," << prev_y << " ";
    }
    svg << "\"/>\n";
    const double ly = T + 12 + 16 * row++;
    svg << "<line x1=\"" << L + W + 10 << "\" y1=\"" << ly - 4 << "\" x2=\"" << L + W + 30 << "\" y2=\"" << ly - 4
        << "\" stroke=\"" << s.color << "\" stroke-width=\"2\"/><text x=\"" << L + W + 34 << "\" y=\"" << ly << "\">"
        << Escape(s.label) << "</text>\n";
  }
  svg << "</svg>\n";
  WriteFileAtomically(path, svg.str());
}

}  // namespace vical

#include "core/io/svg_plot.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "core/util/atomic_file.h"

namespace vical {
namespace {

std::string Label(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", std::abs(v) < 1e-12 ? 0.0 : v);
  return b;
}

// A tick label with as many digits as the tick spacing needs (ticks 4.999, 5, 5.001 must not all
// read "5").
std::string TickLabel(double v, double step) {
  if (!(step > 0) || std::abs(v) >= 1e5 || (std::abs(v) < 1e-3 && v != 0 && std::abs(v) > 1e-12)) return Label(v);
  const int decimals = std::clamp(static_cast<int>(std::ceil(-std::log10(step) - 1e-9)), 0, 9);
  char b[40];
  std::snprintf(b, sizeof b, "%.*f", decimals, std::abs(v) < 0.5 * step ? 0.0 : v);
  return b;
}

// Pixel coordinates with one decimal: finer than a screen pixel, and half the bytes of %g.
std::string Px(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

// Tick positions in axis coordinates (log10 of the value on a log axis): 1, 2 or 5 times a power
// of ten, about five over the range; whole decades on a log axis.
std::vector<double> Ticks(double lo, double hi, bool log) {
  std::vector<double> t;
  if (log) {
    const double step = std::max(1.0, std::ceil((hi - lo) / 6));
    for (int k = 0; k <= 12; ++k) {
      const double v = std::ceil(lo) + k * step;
      if (!(v <= hi + 1e-9)) break;
      t.push_back(v);
    }
    if (t.empty()) t = {lo, hi};
    return t;
  }
  const double raw = (hi - lo) / 5;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  const double step = raw / p < 1.5 ? p : raw / p < 3.5 ? 2 * p : raw / p < 7.5 ? 5 * p : 10 * p;
  // Counted, not stepped by addition: far from zero a step below the spacing of doubles would
  // never advance.
  const double first = std::ceil(lo / step);
  for (int k = 0; k <= 12; ++k) {
    const double v = (first + k) * step;
    if (!(v <= hi + 1e-9 * step)) break;
    if (t.empty() || v > t.back()) t.push_back(v);
  }
  if (t.empty()) t = {lo, hi};
  return t;
}

// A perceptually ordered colour scale (dark blue to yellow) at u in [0, 1].
std::string ColourAt(double u) {
  static const double stops[5][3] = {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  u = std::clamp(u, 0.0, 1.0) * 4;
  const int i = std::min(3, static_cast<int>(u));
  const double f = u - i;
  char b[8];
  std::snprintf(b, sizeof b, "#%02x%02x%02x", static_cast<int>(stops[i][0] + f * (stops[i + 1][0] - stops[i][0])),
                static_cast<int>(stops[i][1] + f * (stops[i + 1][1] - stops[i][1])),
                static_cast<int>(stops[i][2] + f * (stops[i + 1][2] - stops[i][2])));
  return b;
}

}  // namespace

std::string XmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

void EnvelopeDecimate(const std::vector<double>& x, const std::vector<double>& y, int buckets,
                      std::vector<double>* x_out, std::vector<double>* y_out) {
  x_out->clear(), y_out->clear();
  const size_t n = std::min(x.size(), y.size());
  if (n <= static_cast<size_t>(2 * buckets) || buckets < 1) {
    x_out->assign(x.begin(), x.begin() + n);
    y_out->assign(y.begin(), y.begin() + n);
    return;
  }
  const double x0 = x.front(), width = (x[n - 1] - x0) / buckets;
  size_t i = 0;
  while (i < n) {
    const int b = width > 0 ? std::min(buckets - 1, static_cast<int>((x[i] - x0) / width)) : 0;
    size_t lo = n, hi = n, j = i;
    for (; j < n && (width > 0 ? std::min(buckets - 1, static_cast<int>((x[j] - x0) / width)) : 0) == b; ++j) {
      if (!std::isfinite(y[j])) continue;
      if (lo == n || y[j] < y[lo]) lo = j;
      if (hi == n || y[j] > y[hi]) hi = j;
    }
    if (lo == n) {  // a bucket without finite values stays a gap
      x_out->push_back(x[i]);
      y_out->push_back(NAN);
    } else {
      const size_t a = std::min(lo, hi), c = std::max(lo, hi);
      x_out->push_back(x[a]);
      y_out->push_back(y[a]);
      if (c != a) x_out->push_back(x[c]), y_out->push_back(y[c]);
    }
    i = j;
  }
}

std::string RenderSvg(const Plot& plot, const std::string& id_in) {
  const PlotOptions& o = plot.options;
  std::string clip_id = "clip-";
  for (char c : id_in.empty() ? plot.name : id_in)
    clip_id += std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' ? c : '_';
  auto tx = [&](double v) { return o.log_x ? std::log10(v) : v; };
  auto ty = [&](double v) { return o.log_y ? std::log10(v) : v; };
  auto usable = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (!o.log_x || x > 0) && (!o.log_y || y > 0);
  };
  const double inf = std::numeric_limits<double>::infinity();
  double x0 = inf, x1 = -inf, y0 = inf, y1 = -inf;
  auto extend = [&](double x, double y) {
    if (!usable(x, y)) return;
    x0 = std::min(x0, tx(x)), x1 = std::max(x1, tx(x));
    y0 = std::min(y0, ty(y)), y1 = std::max(y1, ty(y));
  };
  for (const auto& s : plot.series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      extend(s.x[i], s.y[i]);
      if (i < s.y_hi.size()) extend(s.x[i], s.y_hi[i]);
    }
  if (plot.heatmap) extend(plot.heatmap->x0, plot.heatmap->y0), extend(plot.heatmap->x1, plot.heatmap->y1);
  if (!(x1 >= x0)) x0 = 0, x1 = 1;
  if (!(y1 >= y0)) y0 = 0, y1 = 1;
  if (x1 == x0) x0 -= 0.5, x1 += 0.5;
  if (y1 == y0) y0 -= 0.5, y1 += 0.5;
  if (o.symmetric_y) y1 = std::max(std::abs(y0), std::abs(y1)), y0 = -y1;
  if (!plot.heatmap) {
    const double pad = 0.04 * (y1 - y0);
    y0 -= pad, y1 += pad;
  }
  const bool legend = std::any_of(plot.series.begin(), plot.series.end(), [](const PlotSeries& s) { return !s.label.empty(); });
  const int L = 70, R = legend || plot.heatmap ? 170 : 20, T = 30, B = 45;
  double W = o.width - L - R, H = o.height - T - B;
  if (o.equal_aspect) {  // widen the shorter range so that a unit has one length on both axes
    const double sx = W / (x1 - x0), sy = H / (y1 - y0);
    if (sx > sy) {
      const double c = 0.5 * (x0 + x1), h = 0.5 * W / sy;
      x0 = c - h, x1 = c + h;
    } else {
      const double c = 0.5 * (y0 + y1), h = 0.5 * H / sx;
      y0 = c - h, y1 = c + h;
    }
  }
  auto px = [&](double v) { return L + (tx(v) - x0) / (x1 - x0) * W; };
  auto py = [&](double v) { return T + (1.0 - (ty(v) - y0) / (y1 - y0)) * H; };
  // A heat map's rows run downwards like an image's: y0 of its extent is the top.
  auto py_image = [&](double v) { return T + (v - plot.heatmap->y0) / (plot.heatmap->y1 - plot.heatmap->y0) * H; };

  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" data-plot=\"" << XmlEscape(plot.name) << "\" width=\""
      << o.width << "\" height=\"" << o.height << "\" viewBox=\"0 0 " << o.width << " " << o.height
      << "\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  svg << "<text x=\"" << L << "\" y=\"18\" font-size=\"13\">" << XmlEscape(o.title) << "</text>\n";
  svg << "<defs><clipPath id=\"" << clip_id << "\"><rect x=\"" << L << "\" y=\"" << T << "\" width=\""
      << Px(W) << "\" height=\"" << Px(H) << "\"/></clipPath></defs>\n";

  if (plot.heatmap) {
    const Heatmap& h = *plot.heatmap;
    double vmax = 0;
    for (double v : h.values)
      if (std::isfinite(v)) vmax = std::max(vmax, v);
    const bool capped = std::isfinite(h.colour_max) && h.colour_max > 0 && h.colour_max < vmax;
    if (capped) vmax = h.colour_max;
    const double cw = W / std::max(1, h.cols), ch = H / std::max(1, h.rows);
    svg << "<g shape-rendering=\"crispEdges\">";
    for (int r = 0; r < h.rows; ++r)
      for (int c = 0; c < h.cols; ++c) {
        const double v = h.values[static_cast<size_t>(r) * h.cols + c];
        svg << "<rect x=\"" << Px(L + c * cw) << "\" y=\"" << Px(T + r * ch) << "\" width=\"" << Px(cw + 0.3)
            << "\" height=\"" << Px(ch + 0.3) << "\" fill=\""
            << (std::isfinite(v) ? ColourAt(vmax > 0 ? v / vmax : 0) : std::string("#dddddd")) << "\"/>";
      }
    svg << "</g>\n";
    // Colour bar.
    const double bx = L + W + 20, bh = H;
    for (int k = 0; k < 32; ++k)
      svg << "<rect x=\"" << Px(bx) << "\" y=\"" << Px(T + bh * (31 - k) / 32) << "\" width=\"14\" height=\""
          << Px(bh / 32 + 0.5) << "\" fill=\"" << ColourAt((k + 0.5) / 32) << "\"/>";
    svg << "\n<text x=\"" << Px(bx + 18) << "\" y=\"" << T + 8 << "\">" << (capped ? "&gt;= " : "") << Label(vmax)
        << "</text><text x=\""
        << Px(bx + 18) << "\" y=\"" << Px(T + bh) << "\">0</text><text x=\"" << Px(bx + 18) << "\" y=\""
        << Px(T + bh / 2) << "\">" << XmlEscape(h.value_label) << "</text>\n";
  }

  // Axes, grid and tick labels.
  svg << "<rect class=\"plot-area\" x=\"" << L << "\" y=\"" << T << "\" width=\"" << Px(W) << "\" height=\"" << Px(H)
      << "\" fill=\"none\" stroke=\"#444\"/>\n";
  const std::vector<double> xt = Ticks(x0, x1, o.log_x), yt = Ticks(y0, y1, o.log_y);
  const double x_step = xt.size() > 1 ? xt[1] - xt[0] : 0, y_step = yt.size() > 1 ? yt[1] - yt[0] : 0;
  for (double t : xt) {
    const double X = L + (t - x0) / (x1 - x0) * W;
    if (!plot.heatmap)
      svg << "<line x1=\"" << Px(X) << "\" y1=\"" << T << "\" x2=\"" << Px(X) << "\" y2=\"" << Px(T + H) << "\" stroke=\"#e4e4e4\"/>";
    svg << "<text x=\"" << Px(X) << "\" y=\"" << Px(T + H + 14) << "\" text-anchor=\"middle\">"
        << (o.log_x ? Label(std::pow(10, t)) : TickLabel(t, x_step)) << "</text>\n";
  }
  for (double t : yt) {
    const double value = o.log_y ? std::pow(10, t) : t;
    const double Y = plot.heatmap ? py_image(value) : T + (1.0 - (t - y0) / (y1 - y0)) * H;
    if (!plot.heatmap)
      svg << "<line x1=\"" << L << "\" y1=\"" << Px(Y) << "\" x2=\"" << Px(L + W) << "\" y2=\"" << Px(Y) << "\" stroke=\"#e4e4e4\"/>";
    svg << "<text x=\"" << L - 4 << "\" y=\"" << Px(Y + 4) << "\" text-anchor=\"end\">" << (o.log_y ? Label(value) : TickLabel(value, y_step)) << "</text>\n";
  }
  svg << "<text x=\"" << Px(L + W / 2) << "\" y=\"" << o.height - 8 << "\" text-anchor=\"middle\">" << XmlEscape(o.x_label)
      << "</text>\n<text transform=\"translate(14," << Px(T + H / 2) << ") rotate(-90)\" text-anchor=\"middle\">"
      << XmlEscape(o.y_label) << "</text>\n";

  // Series, clipped to the axes' box.
  svg << "<g clip-path=\"url(#" << clip_id << ")\">\n";
  for (const auto& s : plot.series) {
    const size_t n = std::min(s.x.size(), s.y.size());
    if (s.style == SeriesStyle::kBand) {
      std::string upper, lower;
      for (size_t i = 0; i < n && i < s.y_hi.size(); ++i) {
        if (!usable(s.x[i], s.y[i]) || !usable(s.x[i], s.y_hi[i])) continue;
        upper += Px(px(s.x[i])) + "," + Px(py(s.y_hi[i])) + " ";
        lower = Px(px(s.x[i])) + "," + Px(py(s.y[i])) + " " + lower;
      }
      svg << "<polygon fill=\"" << s.color << "\" fill-opacity=\"0.18\" stroke=\"none\" points=\"" << upper << lower << "\"/>\n";
    } else if (s.style == SeriesStyle::kPoints) {
      // One path of tiny squares: a fraction of the bytes of <circle> elements.
      svg << "<path fill=\"" << s.color << "\" fill-opacity=\"0.6\" d=\"";
      for (size_t i = 0; i < n; ++i)
        if (usable(s.x[i], s.y[i])) svg << "M" << Px(px(s.x[i]) - 1) << " " << Px(py(s.y[i]) - 1) << "h2v2h-2z";
      svg << "\"/>\n";
    } else {
      svg << "<path fill=\"none\" stroke=\"" << s.color << "\" stroke-width=\"1\"" << (s.dashed ? " stroke-dasharray=\"5,3\"" : "")
          << " d=\"";
      double prev_y = NAN;
      bool pen_down = false;
      for (size_t i = 0; i < n; ++i) {
        if (!usable(s.x[i], s.y[i])) {
          pen_down = false, prev_y = NAN;
          continue;
        }
        const double X = px(s.x[i]), Y = py(s.y[i]);
        if (s.style == SeriesStyle::kSteps && std::isfinite(prev_y)) svg << "L" << Px(X) << " " << Px(prev_y);
        svg << (pen_down ? "L" : "M") << Px(X) << " " << Px(Y);
        pen_down = true, prev_y = Y;
      }
      svg << "\"/>\n";
    }
  }
  svg << "</g>\n";
  // Legend.
  int row = 0;
  for (const auto& s : plot.series) {
    if (s.label.empty()) continue;
    const double ly = T + 12 + 16 * row++;
    const double lx = L + W + 10;
    if (s.style == SeriesStyle::kBand)
      svg << "<rect x=\"" << Px(lx) << "\" y=\"" << Px(ly - 9) << "\" width=\"20\" height=\"10\" fill=\"" << s.color
          << "\" fill-opacity=\"0.18\"/>";
    else
      svg << "<line x1=\"" << Px(lx) << "\" y1=\"" << Px(ly - 4) << "\" x2=\"" << Px(lx + 20) << "\" y2=\"" << Px(ly - 4)
          << "\" stroke=\"" << s.color << "\" stroke-width=\"2\"" << (s.dashed ? " stroke-dasharray=\"5,3\"" : "") << "/>";
    svg << "<text x=\"" << Px(lx + 24) << "\" y=\"" << Px(ly) << "\">" << XmlEscape(s.label) << "</text>\n";
  }
  svg << "</svg>\n";
  return svg.str();
}

void WriteSvgPlot(const std::string& path, const Plot& plot) { WriteFileAtomically(path, RenderSvg(plot)); }

}  // namespace vical

#pragma once
// Plots as data (Plot: its curves, bands, points, heat map, axes and caption), which every front
// end draws alike: as SVG here (no plotting dependency needed; the HTML report inlines it), in the
// workbench. What a plot shows is computed in core from the fit (fit_plots.h); only the drawing
// differs between front ends.
#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace vical {

enum class SeriesStyle {
  kLine,    // polyline through (x, y)
  kSteps,   // histogram-style step line
  kPoints,  // one dot per point (scatter)
  kBand,    // filled area between y (lower) and y_hi (upper)
};

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  // non-finite points are skipped (a gap in a line)
  std::vector<double> y_hi;  // upper edge, kBand only
  std::string color = "#1f77b4";
  SeriesStyle style = SeriesStyle::kLine;
  bool dashed = false;
};

// A grid of values drawn as coloured cells (row 0 at the top, as in an image).
struct Heatmap {
  int cols = 0, rows = 0;
  std::vector<double> values;  // row-major, rows x cols; NaN: no data (drawn grey)
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;  // extent in plot coordinates (y0 at the top)
  std::string value_label;     // what a cell's colour means ("corners", "mean |error| [px]")
  double colour_max = NAN;     // the value drawn in the top colour (larger ones too); NaN: the largest
};

struct PlotOptions {
  std::string title, x_label, y_label;
  bool log_x = false, log_y = false;
  int width = 900, height = 320;
  bool equal_aspect = false;  // one unit in x is as long as one in y (scatter of 2-D errors)
  bool symmetric_y = false;   // y range symmetric about zero (residuals)
};

// One figure: `name` is its file stem and anchor ("gyroscope-residuals"), `caption` says what its
// curves and bands mean.
struct Plot {
  std::string name;
  std::vector<PlotSeries> series;
  PlotOptions options;
  std::string caption;
  std::optional<Heatmap> heatmap;
};

// Plots under a heading, with a sentence that introduces them.
struct PlotSection {
  std::string title, text;
  std::vector<Plot> plots;
};

// The plot as an SVG element (no XML declaration: it can be inlined in HTML or written as a file).
// `id` names its internal elements (the clip path) and must be unique in a page that inlines
// several plots; default: the plot's name, letters and digits only.
std::string RenderSvg(const Plot& plot, const std::string& id = "");
// Writes RenderSvg(plot); throws vical::Error naming the file if it cannot be written.
void WriteSvgPlot(const std::string& path, const Plot& plot);

// Text for XML and HTML: < > & " as entities.
std::string XmlEscape(const std::string& s);

// A long series reduced to at most 2 * buckets points for drawing: per bucket of equal x width its
// minimum and maximum in x order, so every spike stays visible (a stride would drop them).
// `x` must be non-decreasing.
void EnvelopeDecimate(const std::vector<double>& x, const std::vector<double>& y, int buckets,
                      std::vector<double>* x_out, std::vector<double>* y_out);

}  // namespace vical

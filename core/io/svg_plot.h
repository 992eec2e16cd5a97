#pragma once
// Plots as data (Plot: its curves, axes and caption), which every front end draws alike: as SVG
// files here (no plotting dependency needed), in the workbench, in the HTML report.
#include <string>
#include <vector>

namespace vical {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  // non-finite points are skipped
  std::string color = "#1f77b4";
  bool steps = false;        // draw as a histogram-style step line
};

struct PlotOptions {
  std::string title, x_label, y_label;
  bool log_x = false, log_y = false;
  int width = 900, height = 320;
};

// One figure: `name` is its file stem ("gyroscope-residuals"), `caption` says what its curves and
// bands mean.
struct Plot {
  std::string name;
  std::vector<PlotSeries> series;
  PlotOptions options;
  std::string caption;
};

// Writes the plot; throws vical::Error naming the file if it cannot be written.
void WriteSvgPlot(const std::string& path, const std::vector<PlotSeries>& series, const PlotOptions& options);

}  // namespace vical

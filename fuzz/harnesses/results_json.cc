// Harnesses for the JSON files `vical report` and the workbench read: results.json, and plots.json
// with every accepted plot drawn.
#include <cmath>

#include "core/pipeline/plots_json.h"
#include "core/pipeline/results_reader.h"
#include "fuzz/harness.h"

namespace vical::fuzz {

void ResultsJson(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("results.json", data, size);
  ResultsFile f;
  if (!ExpectCleanError([&] { f = ReadResultsJson(path); }, {path})) return;
  if (f.has_calibration) {
    if (!f.T_cam_imu.allFinite()) Defect("a non-finite T_cam_imu was accepted");
    const Eigen::Matrix3d R = f.T_cam_imu.topLeftCorner<3, 3>();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6)
      Defect("a T_cam_imu that is not a rigid transform was accepted");
    if (!std::isfinite(f.timeshift_cam_imu_s)) Defect("a non-finite time offset was accepted");
  } else if (f.valid) {
    Defect("a valid result without a calibration was accepted");
  }
}

void PlotsJson(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("plots.json", data, size);
  std::vector<PlotSection> sections;
  if (!ExpectCleanError([&] { sections = ReadPlotsJson(path); }, {path})) return;
  for (const PlotSection& s : sections)
    for (const Plot& p : s.plots) {
      for (const PlotSeries& ps : p.series) {
        if (ps.x.size() != ps.y.size()) Defect("a series with x and y of different lengths was accepted");
        if (ps.style == SeriesStyle::kBand && ps.y_hi.size() != ps.x.size()) Defect("a band without its upper edge was accepted");
      }
      if (p.heatmap && p.heatmap->values.size() != static_cast<size_t>(p.heatmap->cols) * p.heatmap->rows)
        Defect("a heat map whose values do not fill its grid was accepted");
      if (RenderSvg(p).find("</svg>") == std::string::npos) Defect("an accepted plot was not drawn");
    }
}

}  // namespace vical::fuzz

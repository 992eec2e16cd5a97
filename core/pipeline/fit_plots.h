#pragma once
// The plots of a finished calibration, by section (IMU sensors, sample intervals, the camera's
// reprojection errors, coverage): computed here from the fit, drawn by the HTML report
// (report_html.h) and the workbench alike. `analysis` is the fit's residual analysis
// (AnalyzeResiduals) when the caller has one; otherwise it is computed.
#include <vector>

#include "core/diagnostics/residual_analysis.h"
#include "core/io/svg_plot.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/frame_ledger.h"

namespace vical {

struct FitPlotOptions {
  int max_scatter_points = 6000;  // reprojection scatter: every k-th corner beyond this
  int region_cols = 16, region_rows = 12;  // error-by-region grid over the image
  int min_corners_per_region = 5;          // fewer: the cell is drawn as "no data"
  double bias_step_s = 0.05;               // bias curves sampled at this spacing
  void Check() const;
};

std::vector<PlotSection> CalibrationPlots(const Dataset& dataset, const FittedCalibration& fit,
                                          const ResidualAnalysis* analysis = nullptr,
                                          const FitPlotOptions& options = {});

// What the fit's camera error shows of each rig camera (CameraError::Findings), for the report.
std::vector<CalibrationReport::CameraFindings> CameraErrorFindingsOf(const Dataset& dataset, const FittedCalibration& fit);

// The frame ledger of the fit's reference camera (frame_ledger.h).
FrameLedger MakeFrameLedger(const Dataset& dataset, const FittedCalibration& fit);

}  // namespace vical

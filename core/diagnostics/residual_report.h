#pragma once
// The residual analysis as report data: JSON, SVG plots and a sentence per sensor, for discovery's
// report, `vical report` and the workbench (the analysis itself is in residual_analysis.h).
#include <string>
#include <vector>

#include "core/diagnostics/residual_analysis.h"
#include "core/io/json_writer.h"
#include "core/io/svg_plot.h"

namespace vical {

// The findings (cause, sensor, detail) as a JSON array.
void WriteResidualFindingsJson(JsonWriter& w, const std::vector<ResidualFinding>& findings);
// The residual analysis in JSON (discovery.json carries one per step).
void WriteResidualAnalysisJson(JsonWriter& w, const ResidualAnalysis& analysis);
// The plots of a residual analysis, as data: per IMU sensor the whitened residuals over time, the
// predicted versus measured signals (the first 10 s), the whitened-residual histogram against a
// unit Gaussian and the residual spectrum against white noise of unit variance.
std::vector<Plot> ResidualPlots(const ResidualAnalysis& analysis);
// ResidualPlots as SVG files <dir>/<prefix>-<plot name>.svg.
void WriteResidualPlots(const ResidualAnalysis& analysis, const std::string& dir, const std::string& prefix);
// Which physical signals explain each sensor's residual, as a sentence ("" if none does).
std::string DescribeCorrelations(const ResidualAnalysis& analysis, const std::string& sensor);

}  // namespace vical

#pragma once
// The discovery report: discovery.json and the engineer's account in discovery.txt, written from a
// DiscoveryResult (the run itself is in discovery.h).
#include <string>

#include "core/io/svg_plot.h"
#include "core/pipeline/discovery.h"

namespace vical {

// discovery.json as in ../shared/formats.md.
void WriteDiscoveryJson(const DiscoveryResult& result, const std::string& path);
// One step as a "steps" entry of discovery.json (what a live run passes on as each step is decided;
// ReadDiscoveryStepJson reads it back).
std::string DiscoveryStepJson(const DiscoveryStep& step);
// The residual plots of step k's model (k from 0): what plots/step-<k+1>.json holds.
PlotSection DiscoveryStepPlots(const DiscoveryStep& step, int k);
// An engineer's account of the run: what was found, in which order, the evidence, the gain.
std::string FormatDiscoverySummary(const DiscoveryResult& result);
// What `vical discover` writes into `out_dir`: discovery.json, discovery.txt, final/ (the final
// model's results), plots/ with the residual plots of the starting and the final model as SVG and
// every step's model as plots/step-<k>.json (k from 1; the plots.json format: the workbench shows
// a step's model and the next one's side by side, the last step's next being plots/final.json),
// plots.json (before and after, for the report) and report.html.
void WriteDiscoveryOutputs(const DiscoveryResult& result, const std::string& out_dir);

}  // namespace vical

#pragma once
// `vical detect` as a library call (the command line and the workbench run it alike): detect the
// target in every image again (the detection cache refreshed), the coverage of each camera
// (coverage.json, coverage.txt, plots.json), the registered detection outputs the options turn on
// (overlays, video) and report.html, into one output folder.
#include <map>
#include <string>
#include <vector>

#include "core/diagnostics/coverage.h"
#include "core/pipeline/controller.h"

namespace vical {

// coverage.json, coverage.txt and plots.json of every camera of `dataset` (its models as they are)
// into `out_dir`; returns the analyses and appends their text to `text`.
std::vector<CameraCoverage> WriteCoverageOutputs(const Dataset& dataset, const std::string& out_dir, std::string* text);

struct DetectionRunResult {
  std::string summary;       // the coverage text
  std::string outputs;       // ", "-separated what the detection outputs wrote
};

// `output_options`: the detection outputs' options as a command line gives them ("--overlays" ->
// "5", a flag -> "1"); empty: coverage only.
DetectionRunResult RunDetection(const Profile& profile, const PluginRegistry& registry, const RunCallbacks& cb,
                                const std::string& out_dir, const std::map<std::string, std::string>& output_options = {});

}  // namespace vical

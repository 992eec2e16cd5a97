#pragma once
// Plot sections as JSON (plots.json beside results.json): what `vical report` redraws and the
// workbench reads, so that a report can be regenerated without the data or the fit. Numbers keep
// 7 significant digits in x and 6 in y (a drawn point moves by far less than a pixel).
#include <string>
#include <vector>

#include "core/io/svg_plot.h"

namespace vical {

void WritePlotsJson(const std::vector<PlotSection>& sections, const std::string& path);
// Throws vical::Error naming the file and the JSON pointer of a missing or mistyped value.
std::vector<PlotSection> ReadPlotsJson(const std::string& path);

}  // namespace vical

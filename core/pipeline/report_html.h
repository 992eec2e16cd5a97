#pragma once
// report.html: one self-contained file (styles and plots inline, no script, no network) that shows
// an output folder of calibrate, ingest, compare, discover or detect, drawn from the folder's JSON
// files alone (results.json and plots.json; comparison.json and each model's folder;
// discovery.json with final/ and plots.json; coverage.json and plots.json), so that `vical report
// DIR` regenerates it from what a run left.
//
// Plots are static SVG drawn by RenderSvg: they print and convert to PDF as shown, open in any
// browser offline, and need no third-party code; long series are decimated to each bucket's minimum
// and maximum (EnvelopeDecimate) so that no spike is lost.
//
// Every number shown that comes from a JSON file carries the file (data-source on an enclosing
// element) and the value's JSON pointer and scale (data-json, data-scale on its <span>), so a test
// can check what a reader sees against the file.
#include <string>

namespace vical {

struct HtmlReportOptions {
  std::string generator = "vical";  // named in the report's footer ("vical 0.1.0 (commit ...)")
};

// The report of the output folder `dir`; throws vical::Error naming the folder when it holds
// none of the files above, or naming the file and key of one that cannot be read.
std::string RenderHtmlReport(const std::string& dir, const HtmlReportOptions& options = {});
// Writes <dir>/report.html atomically; returns its path.
std::string WriteHtmlReport(const std::string& dir, const HtmlReportOptions& options = {});

}  // namespace vical

#pragma once
// What a path the user opens is: a dataset (an ASL or Kalibr folder, a .bag, an .lcmlog), a
// profile, or a vical output folder (comparison.json, discovery.json, results.json, coverage.json).
#include <string>

namespace vical::ui {

enum class PathKind { kDataset, kProfile, kComparison, kDiscovery, kResults, kCoverage };

// Throws vical::Error naming the path and what it expected where it is none of these.
PathKind ClassifyPath(const std::string& path);
const char* PathKindName(PathKind kind);

}  // namespace vical::ui

#include "ui/models/opened_path.h"

#include <filesystem>

#include "core/util/error.h"

namespace vical::ui {

namespace fs = std::filesystem;

PathKind ClassifyPath(const std::string& path) {
  const fs::path p(path);
  if (!fs::exists(p)) VICAL_THROW(path << ": does not exist");
  if (fs::is_regular_file(p)) {
    const std::string ext = p.extension().string();
    if (ext == ".bag" || ext == ".lcmlog") return PathKind::kDataset;
    if (ext == ".yaml" || ext == ".yml") return PathKind::kProfile;
    if (p.filename() == "comparison.json") return PathKind::kComparison;
    if (p.filename() == "discovery.json") return PathKind::kDiscovery;
    if (p.filename() == "results.json") return PathKind::kResults;
    if (p.filename() == "coverage.json") return PathKind::kCoverage;
  } else if (fs::is_directory(p)) {
    if (fs::exists(p / "comparison.json")) return PathKind::kComparison;
    if (fs::exists(p / "discovery.json")) return PathKind::kDiscovery;
    if (fs::exists(p / "results.json")) return PathKind::kResults;
    if (fs::exists(p / "coverage.json")) return PathKind::kCoverage;
    if (fs::exists(p / "mav0") || fs::exists(p / "imu0.csv")) return PathKind::kDataset;
  }
  VICAL_THROW(path << ": not a dataset, profile or vical output folder (expected a folder with mav0/ or imu0.csv, a "
                      ".bag, an .lcmlog, a profile .yaml, or a folder with comparison.json, discovery.json, "
                      "results.json or coverage.json)");
}

const char* PathKindName(PathKind kind) {
  switch (kind) {
    case PathKind::kDataset: return "dataset";
    case PathKind::kProfile: return "profile";
    case PathKind::kComparison: return "comparison";
    case PathKind::kDiscovery: return "discovery";
    case PathKind::kResults: return "results";
    case PathKind::kCoverage: return "coverage";
  }
  return "?";
}

}  // namespace vical::ui

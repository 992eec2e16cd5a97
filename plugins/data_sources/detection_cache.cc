#include "plugins/data_sources/detection_cache.h"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>

#include "core/io/csv.h"
#include "core/util/error.h"

namespace vical {
namespace fs = std::filesystem;

std::string FileSignature(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(path, ec);
  const auto size = fs::file_size(path, ec);
  const auto mtime = fs::last_write_time(path, ec).time_since_epoch().count();
  return (ec ? path : p.string()) + " " + std::to_string(ec ? 0 : size) + " " + std::to_string(ec ? 0 : mtime);
}

namespace {

YAML::Node KeyNode(const DetectionKey& key) {
  YAML::Node n;
  n["images"] = key.images;
  n["target"] = key.target;
  n["detector"] = key.detector;
  n["window"] = key.window;
  return n;
}

// Writes through a temporary file and a rename, so readers never see half a file.
void WriteAtomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp);
    if (!out) VICAL_THROW(tmp.string() << ": cannot write");
    out << text;
    if (!out) VICAL_THROW(tmp.string() << ": write failed (disk full?)");
  }
  fs::rename(tmp, path);
}

}  // namespace

bool ReadDetectionCache(const std::string& dir, const DetectionKey& key, std::vector<CameraFrame>* frames,
                        DetectionStats* stats, std::string* why) {
  why->clear();
  const fs::path root(dir);
  if (!fs::exists(root / "detection.yaml")) return false;
  YAML::Node y;
  try {
    y = YAML::LoadFile((root / "detection.yaml").string());
    const YAML::Node k = y["key"];
    const DetectionKey cached{k["images"].as<std::string>(""), k["target"].as<std::string>(""),
                              k["detector"].as<std::string>(""), k["window"].as<std::string>("")};
    if (!(cached == key)) {
      *why = cached.images != key.images     ? "the images changed"
             : cached.target != key.target   ? "the target changed (" + cached.target + " -> " + key.target + ")"
             : cached.detector != key.detector ? "the detector changed"
                                               : "the time window changed";
      return false;
    }
  } catch (const YAML::Exception& e) {
    *why = (root / "detection.yaml").string() + " cannot be read (" + e.what() + ")";
    return false;
  }
  std::map<int64_t, CameraFrame> by_time;
  std::vector<int64_t> order;
  const std::string frames_csv = (root / "frames.csv").string(), corners_csv = (root / "corners.csv").string();
  if (!fs::exists(frames_csv) || !fs::exists(corners_csv)) {
    *why = dir + " lacks frames.csv or corners.csv";
    return false;
  }
  ReadCsv(frames_csv, [&](const CsvRow& row) {
    CsvRequireFields(frames_csv, row, 1, "timestamp [ns], corners");
    const int64_t t = CsvInt64(frames_csv, row, 0, "timestamp");
    by_time[t].t_ns = t;
    order.push_back(t);
  });
  ReadCsv(corners_csv, [&](const CsvRow& row) {
    CsvRequireFields(corners_csv, row, 4, "timestamp [ns], point_id, u [px], v [px]");
    const int64_t t = CsvInt64(corners_csv, row, 0, "timestamp");
    auto it = by_time.find(t);
    if (it == by_time.end()) VICAL_THROW(corners_csv << ":" << row.line << ": timestamp " << t << " ns is not in " << frames_csv);
    it->second.corners.push_back({static_cast<int>(CsvInt64(corners_csv, row, 1, "point_id")),
                                  Eigen::Vector2d(CsvDouble(corners_csv, row, 2, "u"), CsvDouble(corners_csv, row, 3, "v"))});
  });
  frames->clear();
  for (int64_t t : order) frames->push_back(std::move(by_time[t]));
  *stats = DetectionStats();
  stats->from_cache = true;
  stats->cache_dir = dir;
  stats->images = y["images"].as<int>(0);
  stats->skipped = y["skipped"].as<int>(0);
  stats->with_target = y["with_target"].as<int>(0);
  stats->tracked = y["tracked"].as<int>(0);
  for (const auto& p : y["problems"]) stats->problems.push_back(p.as<std::string>());
  return true;
}

void WriteDetectionCache(const std::string& dir, const DetectionKey& key, const std::vector<CameraFrame>& frames,
                         const DetectionStats& stats) {
  const fs::path root(dir);
  fs::create_directories(root);
  fs::remove(root / "detection.yaml");  // invalid until everything else is written
  std::ostringstream fr, co;
  fr << "#timestamp [ns],corners\n";
  co << "#timestamp [ns],point_id,u [px],v [px]\n" << std::setprecision(17);
  for (const CameraFrame& f : frames) {
    fr << f.t_ns << "," << f.corners.size() << "\n";
    for (const auto& c : f.corners) co << f.t_ns << "," << c.point_id << "," << c.uv.x() << "," << c.uv.y() << "\n";
  }
  WriteAtomically(root / "frames.csv", fr.str());
  WriteAtomically(root / "corners.csv", co.str());
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "key" << YAML::Value << KeyNode(key) << YAML::Key << "images" << YAML::Value
    << stats.images << YAML::Key << "skipped" << YAML::Value << stats.skipped << YAML::Key << "with_target"
    << YAML::Value << stats.with_target << YAML::Key << "tracked" << YAML::Value << stats.tracked << YAML::Key << "problems" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : stats.problems) y << p;
  y << YAML::EndSeq << YAML::EndMap;
  WriteAtomically(root / "detection.yaml", std::string(y.c_str()) + "\n");
}

}  // namespace vical

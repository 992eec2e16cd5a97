#include "core/pipeline/batch.h"

#include <glob.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "core/io/yaml_util.h"
#include "core/util/error.h"

namespace vical {
namespace fs = std::filesystem;

namespace {

bool IsGlob(const std::string& s) { return s.find_first_of("*?[") != std::string::npos; }

std::vector<std::string> Expand(const std::string& pattern) {
  glob_t g{};
  std::vector<std::string> out;
  if (::glob(pattern.c_str(), 0, nullptr, &g) == 0)
    for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  ::globfree(&g);
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

BatchManifest LoadBatchManifest(const std::string& path) {
  const YamlDoc doc = LoadYamlFile(path);
  const YAML::Node& root = doc.root;
  if (!root.IsMap()) VICAL_THROW(path << ": a batch manifest must be a YAML map (schema_version, run, datasets)");
  RejectUnknownKeys(doc, root, {"schema_version", "run", "profile", "datasets"}, "the manifest");
  BatchManifest m;
  m.path = path;
  m.schema_version = ReadInt(doc, Require(doc, root, "schema_version", "the manifest"), "schema_version");
  if (m.schema_version != 1)
    VICAL_THROW(Where(doc, root["schema_version"]) << ": schema_version " << m.schema_version
                                                   << " is not supported (this vical reads 1)");
  const fs::path dir = fs::path(path).parent_path();
  auto resolve = [&](const std::string& p) {
    return p.empty() || fs::path(p).is_absolute() || dir.empty() ? p : (dir / p).lexically_normal().string();
  };
  if (root["run"]) {
    m.run = ReadString(doc, root["run"], "run");
    if (m.run != "calibrate" && m.run != "compare" && m.run != "discover")
      VICAL_THROW(Where(doc, root["run"]) << ": run '" << m.run << "' is not one of calibrate, compare, discover");
  }
  if (root["profile"]) m.profile = resolve(ReadString(doc, root["profile"], "profile"));
  const YAML::Node list = Require(doc, root, "datasets", "the manifest");
  if (!list.IsSequence() || list.size() == 0)
    VICAL_THROW(Where(doc, list) << ": 'datasets' must be a list of paths or {path, name, profile} entries");
  std::map<std::string, std::string> seen;  // name -> where
  for (const YAML::Node& e : list) {
    std::string pattern, name, profile = m.profile;
    if (e.IsScalar()) {
      pattern = ReadString(doc, e, "datasets entry");
    } else if (e.IsMap()) {
      RejectUnknownKeys(doc, e, {"path", "name", "profile"}, "a datasets entry");
      pattern = ReadString(doc, Require(doc, e, "path", "a datasets entry"), "path");
      if (e["name"]) name = ReadString(doc, e["name"], "name");
      if (e["profile"]) profile = resolve(ReadString(doc, e["profile"], "profile"));
    } else {
      VICAL_THROW(Where(doc, e) << ": a datasets entry must be a path or a map with 'path'");
    }
    const std::string where = Where(doc, e);
    std::vector<std::string> paths = {resolve(pattern)};
    if (IsGlob(pattern)) {
      paths = Expand(resolve(pattern));
      if (paths.empty()) VICAL_THROW(where << ": '" << pattern << "' matches nothing");
      if (!name.empty() && paths.size() > 1)
        VICAL_THROW(where << ": 'name' given for a glob that matches " << paths.size() << " datasets");
    }
    for (const std::string& p : paths) {
      BatchDataset d;
      d.path = p;
      d.profile = profile;
      d.where = where;
      d.name = name.empty() ? fs::path(p).lexically_normal().filename().string() : name;
      if (d.name.empty() || d.name == "." || d.name == "..") d.name = fs::path(p).lexically_normal().parent_path().filename().string();
      if (d.name.empty() || d.name.find('/') != std::string::npos || d.name[0] == '.')
        VICAL_THROW(where << ": '" << d.name << "' cannot name an output folder (give 'name')");
      if (const auto it = seen.find(d.name); it != seen.end())
        VICAL_THROW(where << ": the name '" << d.name << "' (of " << p << ") is taken by the entry at " << it->second
                          << "; give 'name' to tell them apart");
      seen[d.name] = where;
      m.datasets.push_back(std::move(d));
    }
  }
  return m;
}

BatchShard BatchShard::Parse(const std::string& text) {
  BatchShard s;
  const size_t slash = text.find('/');
  char* end = nullptr;
  bool ok = slash != std::string::npos && slash > 0;
  if (ok) {
    const std::string a = text.substr(0, slash), b = text.substr(slash + 1);
    const long i = std::strtol(a.c_str(), &end, 10);
    ok = *end == '\0';
    const long n = std::strtol(b.c_str(), &end, 10);
    ok = ok && !b.empty() && *end == '\0' && n >= 1 && n <= 100000 && i >= 0 && i < n;
    s.index = static_cast<int>(i);
    s.count = static_cast<int>(n);
  }
  if (!ok) VICAL_THROW("--shard '" << text << "': expected i/N with 0 <= i < N (e.g. 0/4; Slurm: $SLURM_ARRAY_TASK_ID/N)");
  return s;
}

std::string BatchShard::Label() const {
  if (count == 1) return "";
  return "shard-" + std::to_string(index) + "-of-" + std::to_string(count);
}

}  // namespace vical

#include "core/io/sensor_io.h"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "core/io/csv.h"
#include "core/io/yaml_util.h"
#include "core/util/error.h"

namespace vical {

namespace {

// Appends the numbers of a scalar or a (nested) sequence; false where something is not a number.
bool Flatten(const YAML::Node& node, std::vector<double>* out, int depth) {
  if (depth > 4) return false;
  if (node.IsScalar()) {
    try {
      out->push_back(node.as<double>());
      return true;
    } catch (const YAML::Exception&) {
      return false;
    }
  }
  if (!node.IsSequence()) return false;
  for (const auto& item : node)
    if (!Flatten(item, out, depth + 1)) return false;
  return true;
}

}  // namespace

SensorConfig SensorConfigFromYaml(const YamlDoc& doc, const YAML::Node& map, const std::string& what) {
  if (!map.IsMap()) VICAL_THROW(Where(doc, map) << ": " << what << ": expected a map of keys");
  SensorConfig c;
  c.path = doc.path;
  for (const auto& kv : map) {
    const std::string key = KeyOf(doc, kv.first);
    SensorConfig::Value v;
    v.line = kv.first.Mark().line + 1;
    if (kv.second.IsMap())
      VICAL_THROW(Where(doc, kv.first) << ": " << key << ": a nested map; a sensor's keys are numbers, lists of numbers or text");
    if (kv.second.IsScalar()) {
      try {
        v.numbers = {kv.second.as<double>()};
      } catch (const YAML::Exception&) {
        v.is_text = true;
        v.text = kv.second.as<std::string>();
      }
    } else if (kv.second.IsSequence()) {
      if (!Flatten(kv.second, &v.numbers, 0))
        VICAL_THROW(Where(doc, kv.first) << ": " << key << ": a list must hold numbers only (a matrix as rows of numbers)");
    } else {
      v.is_text = true;  // null: an empty value
    }
    if (c.values.count(key)) VICAL_THROW(Where(doc, kv.first) << ": " << key << ": given twice");
    c.values[key] = std::move(v);
  }
  return c;
}

SensorConfig ReadSensorConfig(const std::string& path) {
  const YamlDoc doc = LoadYamlFile(path);
  if (!doc.root.IsMap()) VICAL_THROW(path << ": expected a map of keys (sensor_type, noise, ...)");
  return SensorConfigFromYaml(doc, doc.root, path);
}

std::vector<SensorSample> ReadSensorCsv(const std::string& path, const std::vector<std::string>& fields) {
  std::string layout = "timestamp [ns]";
  for (const auto& f : fields) layout += ", " + f;
  std::vector<SensorSample> samples;
  int previous_line = 0;
  const int n = static_cast<int>(fields.size());
  ReadCsv(path, [&](const CsvRow& row) {
    CsvRequireFields(path, row, n + 1, layout.c_str());
    SensorSample s;
    s.t_ns = CsvInt64(path, row, 0, "timestamp");
    s.values.resize(n);
    for (int i = 0; i < n; ++i) s.values[i] = CsvDouble(path, row, i + 1, fields[i].c_str());
    if (!samples.empty() && s.t_ns <= samples.back().t_ns)
      VICAL_THROW(path << ":" << row.line << ": timestamp " << s.t_ns << " ns is not after the previous sample's (line "
                       << previous_line << ")");
    previous_line = row.line;
    samples.push_back(std::move(s));
  });
  if (samples.empty()) VICAL_THROW(path << ": no samples");
  return samples;
}

void WriteSensorStream(const SensorStream& stream, const std::string& dir) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  const std::string yaml_path = (fs::path(dir) / "sensor.yaml").string();
  {
    YAML::Emitter e;
    e.SetDoublePrecision(17);
    e << YAML::BeginMap << YAML::Key << "sensor_type" << YAML::Value << stream.type;
    for (const auto& [key, v] : stream.config.values) {
      if (key == "sensor_type") continue;
      e << YAML::Key << key << YAML::Value;
      if (v.is_text) e << v.text;
      else if (v.numbers.size() == 1) e << v.numbers[0];
      else e << YAML::Flow << v.numbers;
    }
    e << YAML::EndMap;
    std::ofstream out(yaml_path);
    out << "# " << stream.name << ": a stream of the sensor plugin '" << stream.type << "' (vical)\n" << e.c_str() << "\n";
    if (!out) VICAL_THROW(yaml_path << ": cannot be written");
  }
  const std::string csv_path = (fs::path(dir) / "data.csv").string();
  std::FILE* f = std::fopen(csv_path.c_str(), "w");
  if (!f) VICAL_THROW(csv_path << ": cannot be written");
  std::fprintf(f, "#timestamp [ns]");
  for (const auto& field : stream.fields) std::fprintf(f, ",%s", field.c_str());
  std::fprintf(f, "\n");
  for (const SensorSample& s : stream.samples) {
    std::fprintf(f, "%lld", static_cast<long long>(s.t_ns));
    for (double x : s.values) std::fprintf(f, ",%.17g", x);
    std::fprintf(f, "\n");
  }
  if (std::fclose(f) != 0) VICAL_THROW(csv_path << ": cannot be written");
}

}  // namespace vical

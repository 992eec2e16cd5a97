#include "plugins/data_sources/sensor_streams.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include "core/io/sensor_io.h"
#include "core/util/error.h"

namespace vical {
namespace fs = std::filesystem;

std::optional<SensorStream> OpenSensorStream(const std::string& name, SensorConfig config, const PluginRegistry& registry,
                                             const std::string& where, const WarningCallback& warn) {
  if (!config.Has("sensor_type")) return std::nullopt;
  const std::string type = config.Text("sensor_type");
  if (!registry.Has(PluginKind::kSensor, type)) {
    // EuRoC's own sensor types, which no sensor plugin reads.
    static const std::set<std::string> kEuroc = {"imu", "camera", "visual-inertial", "position", "pose"};
    if (!kEuroc.count(type) && warn) {
      std::string known;
      for (const auto& n : registry.Names(PluginKind::kSensor)) known += (known.empty() ? "" : ", ") + n;
      warn(config.Where("sensor_type") + ": sensor_type '" + type + "' is no registered sensor (known: " +
           (known.empty() ? "none" : known) + "): " + name + " is not read (its plugin not on the plugin path?)");
    }
    return std::nullopt;
  }
  const std::string prefix = registry.SensorStreamPrefix(type);
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
      name.find_first_not_of("0123456789", prefix.size()) != std::string::npos)
    VICAL_THROW(where << ": a stream of sensor '" << type << "' is named " << prefix << "<n> (" << prefix << "0, "
                      << prefix << "1, ...), not '" << name << "'");
  SensorStream s;
  s.name = name;
  s.type = type;
  const auto model = registry.CreateSensor(type);
  s.fields = model->fields();
  model->Configure(config);  // a bad value is refused here, naming the file and key
  s.config = std::move(config);
  return s;
}

std::vector<SensorStream> SensorStreamsBeside(const std::string& dir, const PluginRegistry& registry,
                                              const WarningCallback& warn) {
  std::set<std::string> prefixes;
  for (const std::string& type : registry.Names(PluginKind::kSensor)) prefixes.insert(registry.SensorStreamPrefix(type));
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir.empty() ? "." : dir, ec)) {
    if (!e.is_regular_file() || e.path().extension() != ".yaml") continue;
    const std::string stem = e.path().stem().string();
    for (const std::string& p : prefixes)
      if (stem.size() > p.size() && stem.compare(0, p.size(), p) == 0 &&
          stem.find_first_not_of("0123456789", p.size()) == std::string::npos)
        files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<SensorStream> out;
  for (const fs::path& f : files)
    if (auto s = OpenSensorStream(f.stem().string(), ReadSensorConfig(f.string()), registry, f.string(), warn))
      out.push_back(std::move(*s));
  return out;
}

size_t SortSensorSamples(std::vector<SensorSample>* samples) {
  auto by_time = [](const SensorSample& a, const SensorSample& b) { return a.t_ns < b.t_ns; };
  std::stable_sort(samples->begin(), samples->end(), by_time);
  const size_t before = samples->size();
  samples->erase(std::unique(samples->begin(), samples->end(),
                             [](const SensorSample& a, const SensorSample& b) { return a.t_ns == b.t_ns; }),
                 samples->end());
  return before - samples->size();
}

void KeepSensorWindow(const TimeWindow& window, int64_t t0_ns, std::vector<SensorSample>* samples) {
  if (window.all()) return;
  samples->erase(std::remove_if(samples->begin(), samples->end(),
                                [&](const SensorSample& x) { return !window.Contains(x.t_ns, t0_ns); }),
                 samples->end());
}

}  // namespace vical

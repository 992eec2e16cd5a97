#pragma once
// Reading and writing a sensor plugin's stream in the ASL layout: mav0/<name>/sensor.yaml (the
// `sensor_type` naming the plugin, and the keys the plugin reads: noise, initial values) and
// mav0/<name>/data.csv (a timestamp [ns] and one column per field the plugin declares).
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/io/yaml_util.h"

namespace vical {

// Every top-level key of a YAML map: numbers, (nested) lists of numbers flattened row by row,
// strings. Nested maps are refused (a plugin's keys are flat). Throws naming the file and line.
SensorConfig ReadSensorConfig(const std::string& path);
// The same from a map node of a larger file (a scenario's sensor `config:`), keys as given.
SensorConfig SensorConfigFromYaml(const YamlDoc& doc, const YAML::Node& map, const std::string& what);

// data.csv: "timestamp, <field 1>, ..., <field n>", stamps strictly increasing. Throws naming
// the file and line of a short row, a bad number or a stamp out of order.
std::vector<SensorSample> ReadSensorCsv(const std::string& path, const std::vector<std::string>& fields);

// The stream as the ASL layout holds it, into <dir> (sensor.yaml with sensor_type and the
// config's values as given, data.csv). Throws naming a file that cannot be written.
void WriteSensorStream(const SensorStream& stream, const std::string& dir);

}  // namespace vical

#pragma once
// What every data source does with the streams of sensor plugins (core/estimator/sensor_model.h):
// a stream's configuration YAML names its sensor_type; a registered type gives the stream its
// model's fields and is configured (a bad value is refused naming the file and key), an unknown one
// is warned about and not read. Where the samples come from is the source's: mav0/<name>/data.csv
// (ASL), a bag topic, an LCM channel.
#include <optional>
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/pipeline/registry.h"

namespace vical {

// The stream `name` configured by `config` (its file's sensor_type): its type and fields, without
// samples. nullopt where the config has no sensor_type, or names one that is not registered (then
// `warn` is told, naming the file, line and the known sensors; EuRoC's own types pass quietly).
// Throws vical::Error where `name` is not <the sensor's stream prefix><n> ("mag0"), naming `where`.
std::optional<SensorStream> OpenSensorStream(const std::string& name, SensorConfig config, const PluginRegistry& registry,
                                             const std::string& where, const WarningCallback& warn);

// The streams configured beside a bag or log: every <dir>/<prefix><n>.yaml, for the stream prefix
// of each registered sensor ("mag0.yaml"), in name order, without samples. The YAML holds the
// sensor_type and the keys its plugin reads, as mav0/<name>/sensor.yaml does, and optionally
// `rostopic` (a bag's topic of the stream).
std::vector<SensorStream> SensorStreamsBeside(const std::string& dir, const PluginRegistry& registry,
                                              const WarningCallback& warn);

// Orders a stream read from messages by stamp and drops repeated stamps; returns how many dropped.
size_t SortSensorSamples(std::vector<SensorSample>* samples);

// Leaves out the samples outside `window` (counted from t0_ns, the first IMU sample).
void KeepSensorWindow(const TimeWindow& window, int64_t t0_ns, std::vector<SensorSample>* samples);

}  // namespace vical

#pragma once
// A sensor plugin for the tests of the data sources' sensor streams: one temperature per sample,
// no factors (the way a stream travels through a source is the point, not its model).
#include <memory>

#include "core/estimator/sensor_model.h"
#include "core/pipeline/registry.h"

namespace vical::testing {

class ThermometerSensor final : public SensorModel {
 public:
  std::string name() const override { return "thermometer"; }
  std::vector<std::string> fields() const override { return {"T [degC]"}; }
  void Configure(const SensorConfig& c) override { sigma_ = c.Number("noise_density"); }
  std::vector<double> NoiseSigma() const override { return {sigma_}; }
  int AddFactors(const SensorStream&, const SensorVariables&, EstimatorGraph*) override { return 0; }
  std::vector<double> Predict(const SensorKinematics&) const override { return {20.0}; }

 private:
  double sigma_ = 0;
};

// Registers it as "thermometer" with the stream prefix "temp" (streams temp0, temp1, ...).
inline void AddThermometer(PluginRegistry* registry) {
  registry->AddSensor("thermometer", "test sensor", "temp", [] { return std::make_unique<ThermometerSensor>(); });
}

}  // namespace vical::testing

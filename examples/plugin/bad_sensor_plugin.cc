// Sensor plugins that vical must refuse, one per BAD_SENSOR variant (examples/plugin/CMakeLists.txt
// builds each as its own library): 1, a stream prefix that clashes with the built-in IMU streams;
// 2, a factor on a parameter block that is no variable of the graph; 3, built for another API version.
#include <ceres/autodiff_cost_function.h>

#include <memory>

#include "core/estimator/sensor_model.h"
#include "core/pipeline/plugin_abi.h"
#include "core/pipeline/registry.h"

namespace {

// A scalar sensor measuring a parameter of its own directly (no spline term).
struct Direct {
  explicit Direct(double x) : x(x) {}
  template <typename T>
  bool operator()(const T* p, T* r) const {
    r[0] = p[0] - T(x);
    return true;
  }
  double x;
};

class ScalarSensor final : public vical::SensorModel {
 public:
  std::string name() const override { return "bad-scalar"; }
  std::vector<std::string> fields() const override { return {"x [1]"}; }
  void Configure(const vical::SensorConfig&) override {}
  std::vector<double> NoiseSigma() const override { return {1.0}; }
  int AddFactors(const vical::SensorStream& stream, const vical::SensorVariables& vars, vical::EstimatorGraph* graph) override {
    // The mistake: storage from the graph, but never declared with AddVariable.
    double* level = graph->Allocate(1, 0.0);
    for (const auto& s : stream.samples) {
      vical::Factor f;
      f.kind = vars.prefix + "scalar";
      f.cost = std::make_shared<ceres::AutoDiffCostFunction<Direct, 1, 1>>(new Direct(s.values[0]));
      f.blocks = {level};
      f.measurement_dim = 1;
      f.t_ns = s.t_ns;
      graph->AddFactor(std::move(f));
    }
    return static_cast<int>(stream.samples.size());
  }
  std::vector<double> Predict(const vical::SensorKinematics&) const override { return {0.0}; }
};

}  // namespace

extern "C" int vical_plugin_register(vical::PluginRegistry* registry, int api_version) {
#if BAD_SENSOR == 3
  if (api_version != vical::kPluginApiVersion + 1) return 1;  // built for the next version
#else
  if (api_version != vical::kPluginApiVersion) return 1;
#endif
  registry->AddSensor("bad-scalar", "a sensor plugin vical must refuse", BAD_SENSOR == 1 ? "imu" : "scalar",
                      [] { return std::make_unique<ScalarSensor>(); });
  return 0;
}

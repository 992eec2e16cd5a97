// A template sensor plugin: an altimeter (a barometer's height), the smallest useful sensor. Each
// sample is one height h [m] above an unknown reference,
//
//   h = h0 - u_target . p_target_imu(t + d) + n,     u_target = g_target / |g_target| (down),
//
// with h0 the stream's reference height [m] (always estimated) and d its clock offset (vical's).
// Rename the sensor, its prefix and its fields, and replace the functor with your model.
#include <ceres/autodiff_cost_function.h>

#include <cmath>
#include <memory>

#include "core/estimator/sensor_model.h"
#include "core/estimator/spline_factor.h"
#include "core/pipeline/plugin_abi.h"
#include "core/pipeline/registry.h"
#include "core/util/error.h"

namespace {

// The measurement model, templated on the scalar (Ceres differentiates it). Inner cost for
// SplineFactor: [p] (3, the pose spline's position at t + d), then gravity (3) and h0 (1).
template <typename T>
T PredictHeight(const T* p, const T* g, const T* h0) {
  const T norm = ceres::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  return h0[0] - (g[0] * p[0] + g[1] * p[1] + g[2] * p[2]) / norm;
}

struct AltimeterError {
  AltimeterError(double measured, double sigma) : measured(measured), inv_sigma(1 / sigma) {}
  template <typename T>
  bool operator()(const T* p, const T* g, const T* h0, T* residual) const {
    residual[0] = (PredictHeight(p, g, h0) - T(measured)) * T(inv_sigma);
    return true;
  }
  double measured, inv_sigma;
};

class Altimeter final : public vical::SensorModel {
 public:
  std::string name() const override { return "altimeter"; }
  std::vector<std::string> fields() const override { return {"h [m]"}; }

  void Configure(const vical::SensorConfig& c) override {
    const double density = c.Number("noise_density"), rate = c.Number("update_rate");
    if (!(density > 0) || !(rate > 0))
      VICAL_THROW(c.path << ": noise_density [m/sqrt(Hz)] and update_rate [Hz] must be positive");
    sigma_ = density * std::sqrt(rate);
    h0_ = c.NumberOr("h0", 0.0);
  }
  std::vector<double> NoiseSigma() const override { return {sigma_}; }

  int AddFactors(const vical::SensorStream& stream, const vical::SensorVariables& vars, vical::EstimatorGraph* graph) override {
    double* h0 = graph->AddCalibrationVariable(vars.prefix + "h0", vars.prefix + "h0", 1, vical::ManifoldKind::kEuclidean,
                                               "m", &h0_);
    // A height follows the motion too slowly for its clock to show in a hand-held recording: the
    // stream's time offset is held at the configured `time_offset` (a sensor that sees fast motion,
    // as the magnetometer does, leaves it free).
    graph->config().fixed_groups.insert(vars.prefix + "time_offset");
    int used = 0;
    for (const vical::SensorSample& x : stream.samples) {
      vical::SplineFactorSpec spec;
      spec.terms = {{&vars.pose->spline, x.t_ns, {0}, /*shifted=*/true, {vical::kPositionComponents}}};
      spec.static_blocks = {{vars.gravity_target, 3}, {h0, 1}};
      spec.time_offset = vars.time_offset;
      spec.offset_center_s = vars.time_offset_center_s;
      spec.offset_padding_s = vars.time_offset_padding_s;
      spec.inner.reset(new ceres::AutoDiffCostFunction<AltimeterError, 1, 3, 3, 1>(new AltimeterError(x.values[0], sigma_)));
      used += vical::AddSplineFactor(std::move(spec), vars.prefix + "altimeter", 1, 1, sigma_, graph);
    }
    return used;
  }

  std::vector<double> Predict(const vical::SensorKinematics& k) const override {
    return {PredictHeight(k.T_target_imu.t.data(), k.g_target.data(), &h0_)};
  }
  std::map<std::string, std::vector<double>> ConfiguredValues() const override { return {{"h0", {h0_}}}; }

 private:
  double sigma_ = 1, h0_ = 0;
};

}  // namespace

extern "C" int vical_plugin_register(vical::PluginRegistry* registry, int api_version) {
  if (api_version != vical::kPluginApiVersion) return 1;
  registry->AddSensor("altimeter", "template sensor plugin: a barometer's height above a reference", "alt",
                      [] { return std::make_unique<Altimeter>(); });
  return 0;
}

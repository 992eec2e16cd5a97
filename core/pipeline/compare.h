#pragma once
// Model comparison (the shape of the 2017 paper's Table IV): the same data calibrated with
// several IMU models, each with all of its effects estimated, side by side with the final cost,
// residual RMS per sensor, the number of estimated parameters, AIC and BIC, the extrinsic and
// time-offset sigmas and the estimated intrinsics.
#include <string>
#include <vector>

#include "core/pipeline/controller.h"

namespace vical {

struct ModelComparisonRow {
  std::string imu_model;
  CalibrationReport report;
  int num_parameters = 0;        // estimated parameters (tangent dimensions), splines included
  long num_measurements = 0;     // scalar residual components of the measurements
  // -2 ln L up to a constant common to every model of the comparison. With the profile's noise
  // levels: 2 cost. With noise levels estimated from the data (report.noise_levels_used), each model
  // is weighted with its own sigma_k, and 2 cost alone compares nothing (a model that leaves
  // residuals raises its sigma_k and lowers its cost): -2 ln L = sum_k [r_k^T r_k / sigma_k^2 +
  // n_k ln(2 pi sigma_k^2)], here relative to the profile's sigma_k0: 2 cost + sum_k n_k
  // ln(sigma_k^2 / sigma_k0^2).
  double neg2_log_likelihood = 0;
  int num_noise_levels = 0;      // estimated noise levels (parameters of the likelihood too)
  double aic = 0, bic = 0;       // -2 ln L + 2 k',  -2 ln L + k' ln n,  k' = num_parameters + num_noise_levels
};

// -2 ln L of a fit relative to its profile's noise levels (ModelComparisonRow::neg2_log_likelihood),
// and the number of noise levels it estimated.
double RelativeNeg2LogLikelihood(const CalibrationReport& report, int* num_noise_levels = nullptr);
// The same from its parts: the final cost at the fit's weights and its noise levels (used: the
// weights came from them).
double RelativeNeg2LogLikelihood(double final_cost, const std::vector<CalibrationReport::NoiseLevel>& levels, bool used,
                                 int* num_noise_levels = nullptr);

struct ModelComparison {
  std::vector<ModelComparisonRow> rows;
};

// `profile` with the IMU model replaced by `imu_model`, every effect of that model estimated (the
// effects the profile asks of the camera error and of sensor plugins' streams kept).
Profile WithImuModel(const Profile& profile, const std::string& imu_model, const PluginRegistry& registry);

// Calibrates `dataset` once per model; each run uses `profile` with the model replaced and every
// effect of that model estimated (plus the profile's time-offset setting).
// With `with_plots`, each row's report carries its fit's plots (CalibrateDataset).
ModelComparison CompareModels(const Dataset& dataset, const Profile& profile, const std::vector<std::string>& models,
                              const PluginRegistry& registry, const RunCallbacks& callbacks, bool with_plots = false);

std::string FormatComparisonTable(const ModelComparison& comparison);
void WriteComparisonJson(const ModelComparison& comparison, const std::string& path);
// What `vical compare` writes into `out_dir`: a results folder per model (named after it),
// comparison.json, comparison.txt and report.html.
void WriteComparisonOutputs(const ModelComparison& comparison, const std::string& out_dir);

}  // namespace vical

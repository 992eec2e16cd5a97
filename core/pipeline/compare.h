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
  double aic = 0, bic = 0;       // 2 cost + 2 k,  2 cost + k ln n  (cost = 1/2 sum of whitened squares)
};

struct ModelComparison {
  std::vector<ModelComparisonRow> rows;
};

// `profile` with the IMU model replaced by `imu_model`, every effect of that model estimated.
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

#pragma once
// Reading comparison.json and discovery.json back (../shared/formats.md): what the workbench shows
// of a finished `vical compare` or `vical discover` run. Like ReadResultsJson, every key read is
// checked for presence and type; errors name the file and the JSON pointer
// ("comparison.json: /models/1/aic: expected a number or null"). Numbers written as null read as
// NaN.
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "core/diagnostics/coverage.h"
#include "core/pipeline/report.h"

namespace vical {

// One fit of a comparison (a "models" entry).
struct ComparedFit {
  std::string imu_model;
  std::string camera_error;  // "" in files written before it was recorded
  std::vector<std::string> effects;
  double final_cost = 0;
  bool converged = false;
  double reprojection_px_rms = NAN, gyro_rad_s_rms = NAN, accel_m_s2_rms = NAN;
  double direct_levels_rms = NAN;  // the direct camera error's grey-level residual, where it was the camera error
  int num_parameters = 0;
  long long num_measurements = 0;
  double neg2_log_likelihood = NAN;  // -2 ln L relative to the profile's noise (compare.h); NaN in older files
  double aic = 0, bic = 0;
  Eigen::Matrix4d T_cam_imu = Eigen::Matrix4d::Identity();
  double timeshift_cam_imu_s = 0;
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  double sigma_timeshift_s = NAN;
  std::vector<ParameterEstimate> parameters;
  double wall_s = NAN;  // the fit's whole run; NaN in files written before it was recorded
};

struct ComparisonFile {
  std::vector<ComparedFit> models;
};

ComparisonFile ReadComparisonJson(const std::string& path);

// One step of a discovery run (a "steps" entry).
struct DiscoveryFileStep {
  std::string imu_model, camera_error;
  std::vector<std::string> effects;
  double cost = 0, bic = 0;
  int num_parameters = 0;
  std::map<std::string, double> residuals;  // the step's "residuals" object
  Eigen::Matrix4d T_cam_imu = Eigen::Matrix4d::Identity();
  double timeshift_cam_imu_s = 0;
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  double sigma_timeshift_s = NAN;
  struct Candidate {
    std::string effect;
    double statistic = 0;
    int dof = 0;
    double p_value = NAN, log10_p = NAN, log10_p_adjusted = NAN, predicted_gain = NAN;
  };
  std::vector<Candidate> candidates;  // most significant first
  std::string accepted;               // empty: none
  std::string decision;
  bool has_gain = false;  // the accepted effect was refitted: measured gain below
  double delta_cost = NAN, delta_bic = NAN;
  std::map<std::string, double> rms_before, rms_after;
};

struct DiscoveryFile {
  std::vector<DiscoveryFileStep> steps;
  std::vector<std::string> causes;
  struct Unexplained {
    std::string sensor, signature;
    double log10_p = NAN;
  };
  std::vector<Unexplained> unexplained;
  double wall_s = NAN;
};

DiscoveryFile ReadDiscoveryJson(const std::string& path);
// One step as DiscoveryStepJson (discovery_report.h) writes it; `what` names it in errors.
DiscoveryFileStep ReadDiscoveryStepJson(const std::string& text, const std::string& what);

// coverage.json (`vical detect`): every camera's coverage as AnalyzeCoverage found it, without the
// per-frame distances and angles (the file keeps their histograms). Throws naming the file and key.
struct CoverageFile {
  std::string dataset, target;
  std::vector<CameraCoverage> cameras;
};
CoverageFile ReadCoverageJson(const std::string& path);

}  // namespace vical

#pragma once
// Monte Carlo study: N seeded trials of simulate + calibrate, and per calibration parameter the
// error statistics against the truth together with the estimator's reported sigma.
#include <functional>
#include <string>
#include <vector>

#include "core/pipeline/controller.h"
#include "core/pipeline/discovery.h"
#include "core/simulation/simulator.h"

namespace vical {

struct TrialResult {
  int trial = 0;
  bool ok = false;
  std::string error;
  std::vector<std::string> names;      // StudyParameterNames(), then each estimated IMU intrinsic
  std::vector<double> errors, sigmas;  // per parameter (SI units)
  double wall_s = 0;
};

struct StudyRow {
  std::string parameter, unit;  // display unit (mm, deg, ms)
  double scale = 1;             // SI -> display unit
  int n = 0;
  double mean_error = 0, std_error = 0, rms_error = 0, mean_sigma = 0;
  double mean_squared_z = 0;    // mean (error/sigma)^2: 1 if sigmas are consistent
  double within_4_sigma = 0;    // fraction of trials with |error| <= 4 sigma
};

struct StudyResult {
  int trials = 0, failures = 0;
  std::vector<TrialResult> trial_results;
  std::vector<StudyRow> rows;
};

// Parameter names in result order: translation x,y,z; rotation x,y,z (left perturbation, camera
// frame); time offset.
const std::vector<std::string>& StudyParameterNames();

// Errors of a calibration against the truth, in StudyParameterNames() order.
void CompareToTruth(const CalibrationReport& report, const SimulationTruth& truth, std::vector<double>* errors,
                    std::vector<double>* sigmas);

// Errors and sigmas of every estimated IMU intrinsic and camera-side effect parameter against the
// truth, one entry per scalar ("imu.accel_M[3]", "imu.C_gyro_i[0]" (rotation error, left
// perturbation), "line_delay[0]", "camera.intrinsics[1]", ...).
void CompareImuIntrinsics(const CalibrationReport& report, const SimulationTruth& truth, std::vector<std::string>* names,
                          std::vector<double>* errors, std::vector<double>* sigmas);

// A rig's further cameras against the truth: each one's T_cam_imu ("cam1.t_x" ... "cam1.rot_z", as
// CompareToTruth's), time offset ("cam1.timeshift") and T_cn_cnm1 ("T_cam1_cam0.t_x" ...). Empty for
// one camera.
void CompareRigToTruth(const CalibrationReport& report, const SimulationTruth& truth, std::vector<std::string>* names,
                       std::vector<double>* errors, std::vector<double>* sigmas);

// The sensor plugins' streams against the truth: each one's time offset ("mag0.time_offset[0]") and
// every estimated variable the plugin's configuration with the truth gives a value for
// (SensorModel::ConfiguredValues: "mag0.hard_iron[0]" ...; a rotation's error as the rotation
// vector of R_estimate R_true^T, left perturbation).
void CompareSensorsToTruth(const CalibrationReport& report, const SimulationTruth& truth, const PluginRegistry& registry,
                           std::vector<std::string>* names, std::vector<double>* errors, std::vector<double>* sigmas);

StudyResult RunStudy(const Scenario& scenario, const Profile& profile, const PluginRegistry& registry, int trials,
                     const std::function<void(const TrialResult&)>& on_trial);
// One trial of RunStudy: simulated with seed scenario.seed + trial, calibrated, compared to the truth.
TrialResult RunStudyTrial(const Scenario& scenario, const Profile& profile, const PluginRegistry& registry, int trial);
// The study of `trials` trials from their results, in any order (they are sorted by trial).
StudyResult SummarizeStudy(std::vector<TrialResult> results, int trials);

// Sharded studies (`vical study --shard i/N`, `vical merge`): a shard runs the trials t with
// t mod N = i and writes them, with their parameter names, to study-shard-i-of-N.json; the merge of
// all N shards summarises them as the unsharded study does: the same table, bit for bit (the
// errors and sigmas round-trip exactly through 17 significant digits).
void WriteStudyShardJson(const std::vector<TrialResult>& results, int trials, int index, int count,
                         const std::string& path);
bool HasStudyShards(const std::string& dir);
// Throws vical::Error naming the file for a shard of another study (other trial or shard count), a
// shard missing, or a trial twice.
StudyResult MergeStudyShards(const std::string& dir);

std::string FormatStudyTable(const StudyResult& result);
void WriteStudyJson(const StudyResult& result, const std::string& path);
// Per parameter, the histogram of the normalised errors error / sigma over the trials against the
// counts a unit Gaussian gives (the report's study plots; `title` heads the section).
std::vector<PlotSection> StudyPlots(const StudyResult& result, const std::string& title);

// The same trials (same seeds, so the same motions and noise) calibrated with several IMU models:
// the repeatability comparison of the 2017 paper's Table IV, with the truth known. Per model, the
// RMS error against the truth (bias and spread together) next to the mean reported sigma.
struct ModelStudy {
  std::string imu_model;
  StudyResult result;
  const StudyRow* Row(const std::string& parameter) const;  // null if absent
};
std::vector<ModelStudy> RunModelStudy(const Scenario& scenario, const Profile& profile,
                                      const std::vector<std::string>& models, const PluginRegistry& registry,
                                      int trials,
                                      const std::function<void(const std::string&, const TrialResult&)>& on_trial);
// Model discovery over seeded datasets of one scenario (false discoveries on a null scenario,
// detection rates on a scenario with a hidden effect), at several magnitudes of its effects.
struct DiscoveryTrial {
  int trial = 0;
  double scale = 1;
  bool ok = false;
  std::string error;
  std::vector<std::string> causes;
  double wall_s = 0;
};
struct DiscoveryStudyRow {
  double scale = 1;
  int trials = 0, failures = 0;
  int any_cause = 0;       // datasets with at least one accepted cause
  int first_expected = 0;  // datasets whose first cause is one of `expected`
  int exactly_expected = 0;  // datasets whose causes are exactly `expected` (in any order)
};
struct DiscoveryStudy {
  std::vector<std::string> expected;
  std::vector<DiscoveryTrial> trials;
  std::vector<DiscoveryStudyRow> rows;  // one per scale
};
// Multiplies every effect of the scenario by `scale`: M = I + s (M - I), C_gyro_i = Exp(s Log C),
// A, lever arms and time offsets times s.
void ScaleScenarioEffects(Scenario* scenario, double scale);
DiscoveryStudy RunDiscoveryStudy(const Scenario& scenario, const Profile& profile, const PluginRegistry& registry,
                                 const DiscoveryOptions& options, const std::vector<std::string>& expected,
                                 const std::vector<double>& scales, int trials,
                                 const std::function<void(const DiscoveryTrial&)>& on_trial);
std::string FormatDiscoveryStudy(const DiscoveryStudy& study);
void WriteDiscoveryStudyJson(const DiscoveryStudy& study, const std::string& path);

std::string FormatModelStudyTable(const std::vector<ModelStudy>& studies);
void WriteModelStudyJson(const std::vector<ModelStudy>& studies, const std::string& path);

}  // namespace vical

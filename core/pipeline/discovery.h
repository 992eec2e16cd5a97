#pragma once
// Model discovery (`vical discover`): start from the profile's model, test every effect the
// registered plugins can add with the score test (core/diagnostics/score_statistics.h), accept the most
// significant one if it is significant after Holm's correction and worth modelling, refit with
// the plugin that models it, measure the gain, and repeat until no candidate passes.
//
// Candidates at each step: the effects of the registered IMU model with the most effects that
// contains the current ones (the "extended model"), not yet estimated, and `time-offset` if it is
// not estimated. One information matrix of the extended model at the current fit tests them all.
// The refit uses the registered IMU model with the fewest effects that has all accepted ones,
// warm-started from the current fit. It runs on the extended model's graph with the effects it
// lacks held neutral, by Gauss-Newton with the extended model's factorisation as preconditioner
// (core/solver/fixed_information.h): no factorisation per refit. Its last linearisation gives the
// next step's score tests their gradient, whose statistics take out the model's own remaining gain
// (core/diagnostics/score_statistics.h). The final model is then certified with its exact information, which also gives
// its exact covariance; Ceres' Levenberg-Marquardt takes over wherever this path does not apply.
#include <map>
#include <string>
#include <vector>

#include "core/diagnostics/residual_analysis.h"
#include "core/geometry/pose.h"
#include "core/diagnostics/score_statistics.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/discovery_options.h"
#include "core/pipeline/effect_checks.h"

namespace vical {


// What one fitted model looked like.
struct ModelSnapshot {
  std::string imu_model, camera_error;
  std::vector<std::string> effects;
  double cost = 0, bic = 0;
  int num_parameters = 0;
  long num_measurements = 0;
  std::map<std::string, ResidualStats> residuals;
  Pose T_cam_imu;  // the model's extrinsics and time offset: how each step moved them
  double timeshift_cam_imu_s = 0;
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  double sigma_timeshift_s = NAN;
};

struct DiscoveryStep {
  ModelSnapshot model;                      // the model tested at this step
  ResidualAnalysis analysis;                // of that model's residuals
  std::vector<ScoreTestResult> candidates;  // sorted, most significant first
  std::string accepted;                     // empty: no candidate passed
  std::string decision;                     // why it was accepted, or why the loop stopped
  bool has_gain = false;
  ModelSnapshot after;                      // the refitted model (has_gain)
  double delta_cost = 0, delta_bic = 0;     // after - before (negative: better)
  std::map<std::string, double> wall_s;     // "analysis", "score tests", "refit"
  int refit_iterations = 0;
  std::string refit_method;  // "fixed-information Gauss-Newton" or "Levenberg-Marquardt"
  AcceptanceCheck acceptance;  // of the chosen candidate (effect_checks.h)
  // The constancy checks of each candidate tried at this step (before its refit, at the step's
  // model with the candidate free), and those refused.
  std::map<std::string, std::vector<ConsistencyCheck>> prechecks;
  struct Refusal {
    std::string effect, reason;
  };
  std::vector<Refusal> refused_candidates;
  // Significant candidates whose signature overlaps the accepted one's (canonical correlation of
  // their parameters at least DiscoveryOptions::ambiguous_overlap), with their statistic.
  struct Ambiguity {
    std::string effect;
    double overlap = 0, statistic = 0;
  };
  std::vector<Ambiguity> ambiguous;
};

struct DiscoveryResult {
  std::vector<DiscoveryStep> steps;
  std::vector<std::string> causes;  // accepted effects in the order found
  CalibrationReport final_report;
  ResidualAnalysis final_analysis;
  std::map<std::string, EffectInfo> effect_info;  // descriptions of every tested effect
  // What the final model leaves that no accepted effect explains (a refused candidate's footprint,
  // and the constancy checks of the final model's time offset and extrinsics).
  std::vector<UnexplainedFinding> unexplained;
  // Every accepted effect's constancy checks at the model with all of them; those refused by them
  // (effect, why), no longer in `causes`.
  std::map<std::string, std::vector<ConsistencyCheck>> cause_checks;
  std::map<std::string, double> cause_statistic;  // each cause's score statistic when accepted
  std::vector<DiscoveryStep::Refusal> refused;  // by the certification at the final model
  std::string certification;  // why the causes could not be certified, if so
  double certification_wall_s = 0;
  std::vector<ConsistencyCheck> structure_checks;
  double wall_s = 0;
  double start_fit_wall_s = 0, final_fit_wall_s = 0;  // the starting fit; converging the final model
  // Noise levels estimated at the starting model (the steps' weights); the final model's are in
  // final_report.noise_levels, re-estimated once the causes are modelled.
  std::vector<CalibrationReport::NoiseLevel> start_noise_levels;
  double final_noise_wall_s = 0;  // re-weighting the final model
  double structure_checks_wall_s = 0;
  std::string final_fit_method;                       // how the final model was converged
};

DiscoveryResult Discover(const Dataset& dataset, const Profile& profile, const PluginRegistry& registry,
                         const DiscoveryOptions& options, const RunCallbacks& callbacks);

}  // namespace vical

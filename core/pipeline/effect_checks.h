#pragma once
// What an effect must show before model discovery accepts it, beyond its score statistic, and what
// a model leaves unexplained.
//
// A significant score statistic says that the residuals have a component along the candidate's
// signature; it does not say that the candidate is the cause. An effect outside the candidate set
// (a clock drift, a rolling shutter, a printed target of another size when those are not
// candidates) also projects onto the signatures of the candidates, and a discovery that accepts
// the best of them names a wrong cause and biases the calibration. So an accepted effect must also
//   1. deliver the gain its score test predicted (the refit's measured cost decrease within a
//      factor 2 of the predicted one),
//   2. improve the information criterion (BIC),
//   3. be the same effect everywhere in the recording: its parameters, fitted separately on parts
//      of the data, agree within their uncertainty. The parts: early and late, slow and fast
//      (dynamic acceleration, angular rate), the target high and low in the image, near and far.
//      A real effect is a constant of the sensor and passes; one that only absorbs another cause
//      takes whatever value fits that cause's footprint in each part, and differs between parts
//      where the two signatures are mixed differently (a scale that absorbs a larger target is 1
//      where gravity dominates and not where the motion's acceleration does).
// Each part's parameters come from one score test of constancy (SplitScoreTests in
// core/solver/fixed_information.h), not from refits: one linearisation serves every partition.
// Discovery tests a candidate before its refit, at the current estimate with the candidate free at
// neutral: the efficient score takes out the candidate's own gradient, so this is the refit's test
// up to the nonlinearity of a step, and only a candidate that is one effect is refitted (for points
// 1 and 2). Holm's correction runs over the partitions of one effect.
//
// The same tests on the model's own time offset and extrinsics name what is left: a time offset
// that moves linearly from window to window (a clock drift), one that depends on where the target
// is in the image (a rolling shutter), extrinsics that depend on the distance or the acceleration
// (a wrong scale of the target or the camera), each reported as an `unexplained` finding with the
// sensor and the signature.
#include <limits>
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/estimator/calibration_problem.h"
#include "core/solver/fixed_information.h"

namespace vical {

// Per factor of a graph, the quantities the partitions split on (NaN where undefined).
struct FactorFeatures {
  std::vector<double> time_s;        // since the first measurement factor
  std::vector<double> acceleration;  // |a_target| of the IMU's motion [m/s^2] (no gravity)
  std::vector<double> rotation;      // |omega| [rad/s]
  std::vector<double> image_row;     // mean row of the target's corners in the nearest frame [px]
  std::vector<double> distance;      // camera to target centre in the nearest frame [m]
  std::vector<char> measurement;     // a measurement factor (not a prior)
};

// From the fitted trajectory of `fit` (its spline, T_cam_imu and time offset) and the dataset's
// frames; `graph` is the graph whose factors are described (the extended model's, on the same
// data).
FactorFeatures ComputeFactorFeatures(const Dataset& dataset, int camera_index, const CalibrationProblem& fit,
                                     const EstimatorGraph& graph);

// One test of constancy of some variables over one partition.
struct ConsistencyCheck {
  std::string subject;    // the effect, or the model's own quantity ("time-offset", "T_cam_imu")
  std::string partition;  // "time", "time windows", "acceleration", "rotation", "image row", "distance"
  int parts = 2;
  std::vector<std::string> variables;
  SplitTestResult split;
  double log10_p = 0, log10_p_adjusted = 0;  // Holm over the checks of one subject
  // How large the parts' difference is against the effect itself: 2 sqrt(T_split / T_effect), about
  // |difference| / |value| for two equal halves (T_effect: the effect's own statistic). NaN: not given.
  double relative = std::numeric_limits<double>::quiet_NaN();
  bool consistent = true;
  std::string description;  // for people: the parts' difference in the variables' units
};

// The constancy of `variables` (free in `graph`, held as in SplitScoreTests) over the given
// partitions ("time windows" splits into `windows` parts of equal measurement count, the others
// into halves at the median). Inconsistent: Holm-adjusted p below alpha and, with an
// `effect_statistic` > 0, a relative difference above `max_relative`. On real data with 10^5
// measurements every small imperfection of the model is significant; an effect that only absorbs
// another cause differs between the parts by as much as its own size (0.7-1.1 for a scale
// standing in for a larger target, above 2 for g-sensitivity standing in for a rolling shutter),
// a real one found beside imperfections by a fraction (0.26 for EuRoC's axis displacement).
std::vector<ConsistencyCheck> CheckConsistency(const EstimatorGraph& graph, const InformationFactor& factor,
                                               const std::vector<std::string>& held, const std::string& subject,
                                               const std::vector<std::string>& variables,
                                               const std::vector<std::string>& partitions,
                                               const FactorFeatures& features, double alpha, int windows = 4,
                                               int num_threads = 2, double effect_statistic = 0,
                                               double max_relative = 0.5);

// The same for several subjects (name, variables, effect statistic) from one linearisation.
struct ConsistencySubject {
  std::string name;
  std::vector<std::string> variables;
  double effect_statistic = 0;
  std::vector<std::string> partitions;  // its own (empty: the call's)
};
std::vector<std::vector<ConsistencyCheck>> CheckConsistencyOfEach(
    const EstimatorGraph& graph, const InformationFactor& factor, const std::vector<std::string>& held,
    const std::vector<ConsistencySubject>& subjects, const std::vector<std::string>& partitions,
    const FactorFeatures& features, double alpha, int windows = 4, int num_threads = 2, double max_relative = 0.5);

// The checks of an accepted effect (points 1-3 above).
struct AcceptanceCheck {
  bool passed = true;
  double predicted_gain = 0, measured_gain = 0;
  bool gain_agrees = true, bic_improves = true;
  std::vector<ConsistencyCheck> consistency;
  std::string reason;  // why it failed ("" if it passed)
};
// `delta_cost`, `delta_bic`: the refit's measured change (negative: better).
AcceptanceCheck CheckAcceptance(const std::string& effect, double predicted_gain, double delta_cost, double delta_bic,
                                std::vector<ConsistencyCheck> consistency);
// The descriptions of the checks that failed, joined by "; " ("" if every check passed).
std::string InconsistencyReason(const std::vector<ConsistencyCheck>& checks);

// Structure the model leaves that no accepted effect explains.
struct UnexplainedFinding {
  std::string sensor;     // "camera clock", "camera", "accelerometer", "gyroscope", ...
  std::string signature;  // what the residuals or the part-wise fits show
  double log10_p = 0;     // its evidence
};

// Findings from the model's own time offset and extrinsics tested for constancy: over time windows
// (a drift; the per-window offsets' linear trend is given), over the target's image row, over the
// distance and over the acceleration.
std::vector<UnexplainedFinding> FindUnexplainedStructure(const EstimatorGraph& graph, const InformationFactor& factor,
                                                         const std::vector<std::string>& held,
                                                         const FactorFeatures& features, double alpha,
                                                         std::vector<ConsistencyCheck>* checks, int num_threads = 2);

}  // namespace vical

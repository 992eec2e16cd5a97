#pragma once
// The score (Lagrange-multiplier) test of candidate model extensions, without refitting.
//
// Let theta be the parameters of the fitted model and beta those of the candidate effects, held
// at their neutral values. At the fit the gradient of the cost with respect to theta vanishes; the
// gradient g_e with respect to a candidate's beta_e does not if the effect is present. One
// Gauss-Newton step on (theta, beta_e) lowers 2*cost by
//     T_e = g_e^T S_e^-1 g_e,   S_e = H_ee - H_e,theta H_theta,theta^-1 H_theta,e
// (S_e: the information about beta_e with theta profiled out). Under the null (beta_e neutral) and a
// correct noise model T_e is chi-square with dim(beta_e) degrees of freedom.
//
// One factorisation serves every candidate: the joint covariance C of all calibration variables of
// the extended model (all candidates free) restricted to the candidates' variables B is the
// inverse of their Schur complement S_B; S_e is the (e, e) block of S_B = C_BB^-1 (candidates
// other than e stay at their neutral values, as they should for the test of e alone).
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "core/solver/solver.h"

namespace vical {

struct CandidateEffect {
  std::string effect;                   // "accel-axis-displacement", "time-offset", ...
  std::vector<std::string> variables;   // its calibration variables in the extended graph
};

struct ScoreTestResult {
  std::string effect;
  std::vector<std::string> variables;
  int dof = 0;
  double statistic = 0;       // T_e
  double log10_p = 0;         // log10 P(chi2_dof >= T_e)
  double log10_p_adjusted = 0;  // Holm's step-down adjustment over the tested family
  double predicted_gain = 0;  // T_e / 2: the cost decrease of one Gauss-Newton step
  std::map<std::string, Eigen::VectorXd> predicted_step;  // that step, per variable (tangent)
  std::map<std::string, Eigen::VectorXd> step_sigma;      // sigma of the step (sqrt diag S_e^-1)
};

// `extended`: ComputeCovariance of the extended model's graph at the current fit (with gradient).
// Throws vical::Error if a candidate's variable is not among its calibration variables.
// The results carry Holm-adjusted p-values over `candidates` as the family.
std::vector<ScoreTestResult> ScoreTests(const CovarianceResult& extended, const std::vector<CandidateEffect>& candidates);

// The same tests for a fit that need not be exactly at its optimum (a refit stops at a tolerance):
// T_e = 2 (gain(S + e) - gain(S)), where gain(A) is the decrease that one Gauss-Newton step over the
// variables A predicts with the extended model's factorised information (`extended.factor`, kept
// by ComputeCovariance; DecreasePredictor), S the fitted model's variables and `gradient` the
// extended model's full gradient at the fit (factor coordinates, FactorGradient). The model's own
// remaining gain is taken out; ScoreTests above assumes it is zero, and a candidate that
// correlates strongly with the model's parameters magnifies it: a refit 0.1 above its optimum read
// 85 instead of 7 for the accelerometer's scale and misalignment. Equal to ScoreTests where the
// model's gradient vanishes. `held`: the extended model's variables that the fit does not
// estimate (the candidates' among them); if one is not a calibration variable the gains cannot be
// formed from the kept columns and the results are ScoreTests' above, with this gradient.
std::vector<ScoreTestResult> ScoreTests(const CovarianceResult& extended, const Eigen::VectorXd& gradient,
                                        const std::vector<CandidateEffect>& candidates,
                                        const std::vector<std::string>& held);

// Sets log10_p_adjusted of each test by Holm's step-down method over `tests` as the family.
void AdjustHolm(std::vector<ScoreTestResult>* tests);

}  // namespace vical

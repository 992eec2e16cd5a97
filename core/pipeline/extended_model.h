#pragma once
// Discovery's extended model: one graph with every candidate effect free, factorised once, on which
// the nested models of the steps are score-tested and refitted with the effects they lack held
// neutral (core/pipeline/discovery.cc). The helpers that name its variables are shared by
// discovery and the tests.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/diagnostics/score_statistics.h"
#include "core/estimator/graph.h"
#include "core/pipeline/controller.h"

namespace vical {

// The extended model at the current fit. Its information matrix is factorised once, at the first
// step; later steps copy the current estimate into it and evaluate only the gradient. The score
// test needs the information at a consistent estimate, and the fits of successive steps differ by
// far less than the information's own scale of variation.
struct ExtendedModel {
  std::string imu_model;
  std::unique_ptr<FittedCalibration> problem;  // never optimised; candidates stay neutral
  CovarianceResult cov;
  std::map<std::string, std::vector<double>> neutral;  // every calibration variable as first built
  // Built, with its information factorised and kept.
  bool HasInformation() const { return problem && cov.ok && cov.factor; }
};

// Each effect's calibration variables in the extended model `ext` (an effect's variables are those
// of its group; "time-offset" is timeshift_cam_imu). Every effect must have some.
std::vector<CandidateEffect> CandidateVariables(const FittedCalibration& ext, const std::vector<std::string>& effects);

// The extended graph's free variables that `model` does not estimate (what a refit of `model` on
// the extended graph holds).
std::vector<std::string> HeldVariables(const EstimatorGraph& extended, const EstimatorGraph& model);

// Puts `model`'s estimate into the extended graph, the variables `model` does not estimate at their
// neutral values (a refused candidate's refit or its checks leave them elsewhere).
void SyncExtended(const EstimatorGraph& model, ExtendedModel* ext);

// Refits `next` (built warm from the current fit) on the extended model's graph, the effects `next`
// lacks held neutral, with the extended model's kept factorisation as the preconditioner
// (SolveWithFixedInformation); copies the estimate into `next` and completes its report, with the
// covariance conditioned from the extended model's or, with `exact`, computed at the estimate.
// False where this does not apply or did not converge; `next` then holds its warm start or a
// partial result, for Levenberg-Marquardt to finish. With `exact` and `keep_factor` the exact
// covariance keeps its factorisation (for the noise traces that follow).
bool RefitOnExtended(const Dataset& dataset, ExtendedModel* ext, FittedCalibration* next, double tolerance, bool exact,
                     const RunCallbacks& cb, bool keep_factor = false);

// Score tests of `candidates` at the current fit, already copied into the extended graph.
std::vector<ScoreTestResult> ScoreTestsAtFit(const ExtendedModel& ext, const EstimatorGraph& fit_graph,
                                             const std::vector<std::string>& candidates);

}  // namespace vical

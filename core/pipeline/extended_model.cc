#include "core/pipeline/extended_model.h"

#include <algorithm>
#include <chrono>

#include "core/solver/fixed_information.h"
#include "core/util/error.h"

namespace vical {

std::vector<CandidateEffect> CandidateVariables(const FittedCalibration& ext, const std::vector<std::string>& effects) {
  std::vector<CandidateEffect> cands;
  for (const auto& e : effects) {
    CandidateEffect c;
    c.effect = e;
    for (const Variable& v : ext.problem->graph().variables())
      if (v.calibration && (e == "time-offset" ? v.group == "timeshift_cam_imu" : v.group == e)) c.variables.push_back(v.name);
    VICAL_CHECK_MSG(!c.variables.empty(), "effect '" << e << "' has no variables in the extended model");
    cands.push_back(std::move(c));
  }
  return cands;
}

std::vector<std::string> HeldVariables(const EstimatorGraph& extended, const EstimatorGraph& model) {
  std::vector<std::string> held;
  for (const Variable& v : extended.variables()) {
    if (!extended.IsFree(v)) continue;
    const Variable* m = model.Find(v.name);
    if (!m || !model.IsFree(*m)) held.push_back(v.name);
  }
  return held;
}

void SyncExtended(const EstimatorGraph& model, ExtendedModel* ext) {
  EstimatorGraph& eg = ext->problem->problem->graph();
  CopyEstimate(model, &eg);
  for (Variable& v : eg.mutable_variables()) {
    const auto it = ext->neutral.find(v.name);
    if (it == ext->neutral.end()) continue;
    const Variable* m = model.Find(v.name);
    if (m && model.IsFree(*m)) continue;
    std::copy(it->second.begin(), it->second.end(), v.data);
  }
}

bool RefitOnExtended(const Dataset& dataset, ExtendedModel* ext, FittedCalibration* next, double tolerance, bool exact,
                     const RunCallbacks& cb, bool keep_factor) {
  if (!ext->HasInformation()) return false;
  EstimatorGraph& eg = ext->problem->problem->graph();
  const EstimatorGraph& ng = next->problem->graph();
  for (const Variable& v : ng.variables()) {
    if (!ng.IsFree(v)) continue;
    const Variable* e = eg.Find(v.name);
    if (!e || e->size != v.size || !eg.IsFree(*e)) return false;
  }
  // Start where `next` starts (the current fit; its new effects neutral). The held variables were
  // never free in a refit, so the extended graph still holds them at their neutral values.
  SyncExtended(ng, ext);
  const std::vector<std::string> held = HeldVariables(eg, ng);
  auto options = FixedInformationOptions::From(next->profile.solver);
  options.function_tolerance = tolerance;
  options.iteration = cb.iteration;
  const auto t0 = std::chrono::steady_clock::now();
  const SolverSummary summary = SolveWithFixedInformation(&eg, *ext->cov.factor, held, options);
  next->report.stage_wall_s["optimise"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CopyEstimate(eg, &next->problem->graph());
  if (!summary.converged) return false;
  return CompleteFit(dataset, next, cb, summary, exact ? nullptr : &ext->cov, keep_factor);
}

std::vector<ScoreTestResult> ScoreTestsAtFit(const ExtendedModel& ext, const EstimatorGraph& fit_graph,
                                             const std::vector<std::string>& candidates) {
  const EstimatorGraph& eg = ext.problem->problem->graph();
  return ScoreTests(ext.cov, FactorGradient(*ext.cov.factor, eg), CandidateVariables(*ext.problem, candidates),
                    HeldVariables(eg, fit_graph));
}

}  // namespace vical

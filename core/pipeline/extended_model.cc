#include "core/pipeline/extended_model.h"

#include "core/util/error.h"

namespace vical {

std::vector<CandidateEffect> CandidateVariables(const FittedCalibration& ext, const std::vector<std::string>& effects) {
  std::vector<CandidateEffect> cands;
  for (const auto& e : effects) {
    CandidateEffect c;
    c.effect = e;
    for (const Variable& v : ext.problem->graph().variables())
      if (v.calibration && (e == "time-offset" ? v.name == "timeshift_cam_imu" : v.group == e)) c.variables.push_back(v.name);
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

}  // namespace vical

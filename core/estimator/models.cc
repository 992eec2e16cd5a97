#include "core/estimator/models.h"

#include <algorithm>

#include "core/util/error.h"

namespace vical {

namespace {

// Throws vical::Error naming the first of `requested` that is not in `known`, listing `known`.
void CheckEffectNames(const char* what, const std::string& name, const std::vector<std::string>& known,
                      const std::vector<std::string>& requested) {
  for (const auto& e : requested) {
    if (std::find(known.begin(), known.end(), e) != known.end()) continue;
    std::string list;
    for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
    VICAL_THROW(what << " '" << name << "' has no effect '" << e << "' (it has: " << (list.empty() ? "none" : list)
                     << ")");
  }
}

}  // namespace

void ImuModel::SetEstimatedEffects(const std::vector<std::string>& effects_in) {
  CheckEffectNames("IMU model", name(), effects(), effects_in);
  estimated_ = effects_in;
}

std::vector<std::string> CameraError::effects() const {
  std::vector<std::string> names;
  for (const EffectInfo& e : DescribeEffects()) names.push_back(e.name);
  return names;
}

void CameraError::SetEstimatedEffects(const std::vector<std::string>& effects_in) {
  // A rig's further camera's effect carries the camera's name ("cam1.rolling-shutter").
  std::vector<std::string> base;
  for (const auto& e : effects_in) base.push_back(SplitEffectName(e).second);
  CheckEffectNames("camera error", name(), effects(), base);
  estimated_ = effects_in;
}

std::pair<std::string, std::string> SplitEffectName(const std::string& effect) {
  const size_t dot = effect.find('.');
  if (dot == std::string::npos || dot == 0) return {std::string(), effect};
  return {effect.substr(0, dot), effect.substr(dot + 1)};
}

bool CameraError::Estimated(const std::string& effect) const {
  return std::find(estimated_.begin(), estimated_.end(), effect) != estimated_.end();
}

}  // namespace vical

#include "core/estimator/models.h"

#include <algorithm>

#include "core/util/error.h"

namespace vical {

void ImuModel::SetEstimatedEffects(const std::vector<std::string>& effects_in) {
  const auto known = effects();
  for (const auto& e : effects_in) {
    if (std::find(known.begin(), known.end(), e) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      VICAL_THROW("IMU model '" << name() << "' has no effect '" << e << "' (it has: "
                                << (list.empty() ? "none" : list) << ")");
    }
  }
  estimated_ = effects_in;
}

std::vector<std::string> CameraError::effects() const {
  std::vector<std::string> names;
  for (const EffectInfo& e : DescribeEffects()) names.push_back(e.name);
  return names;
}

void CameraError::SetEstimatedEffects(const std::vector<std::string>& effects_in) {
  const auto known = effects();
  for (const auto& e : effects_in) {
    if (std::find(known.begin(), known.end(), e) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      VICAL_THROW("camera error '" << name() << "' has no effect '" << e << "' (it has: "
                                   << (list.empty() ? "none" : list) << ")");
    }
  }
  estimated_ = effects_in;
}

bool CameraError::Estimated(const std::string& effect) const {
  return std::find(estimated_.begin(), estimated_.end(), effect) != estimated_.end();
}

}  // namespace vical

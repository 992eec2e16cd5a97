#include "core/pipeline/model_space.h"

#include <algorithm>

namespace vical {

EffectInfo TimeOffsetInfo() {
  return {kTimeOffset, "time offset timeshift_cam_imu between the camera and IMU clocks (1)",
          "the profile's init.timeshift_cam_imu (0 unless given)",
          "IMU residuals proportional to the time derivative of the motion: the camera poses are early or late"};
}

std::set<std::string> ModelEffects(const PluginRegistry& registry, const std::string& model) {
  const auto e = registry.CreateImuModel(model)->effects();
  return {e.begin(), e.end()};
}

std::string ModelWith(const PluginRegistry& registry, const std::set<std::string>& need, bool fewest) {
  std::string best;
  size_t best_n = 0;
  for (const std::string& m : registry.Names(PluginKind::kImuModel)) {
    const auto e = ModelEffects(registry, m);
    if (!std::includes(e.begin(), e.end(), need.begin(), need.end())) continue;
    if (best.empty() || (fewest ? e.size() < best_n : e.size() > best_n)) best = m, best_n = e.size();
  }
  return best;
}

OtherEffects OtherEffectsOf(const Profile& p) {
  return {p.model.time_offset, {p.model.camera_effects.begin(), p.model.camera_effects.end()}};
}

std::set<std::string> CameraErrorEffects(const PluginRegistry& registry, const Profile& p) {
  const auto e = registry.CreateCameraError(p.model.camera_error)->effects();
  return {e.begin(), e.end()};
}

void AddEffect(const std::string& effect, const std::set<std::string>& camera_effects, std::set<std::string>* imu,
               OtherEffects* other) {
  if (effect == kTimeOffset) other->time_offset = true;
  else if (camera_effects.count(effect)) other->camera.insert(effect);
  else imu->insert(effect);
}

Profile ProfileWith(const Profile& base, const std::string& imu_model, const OtherEffects& other,
                    const std::set<std::string>& imu_effects) {
  Profile p = base;
  p.model.imu_model = imu_model;
  p.model.time_offset = other.time_offset;
  p.estimation.estimate_timeshift = other.time_offset;
  p.model.imu_effects.assign(imu_effects.begin(), imu_effects.end());
  p.model.camera_effects.assign(other.camera.begin(), other.camera.end());
  return p;
}

}  // namespace vical

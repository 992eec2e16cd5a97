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
  OtherEffects o{p.model.time_offset, {p.model.camera_effects.begin(), p.model.camera_effects.end()}, {},
                 {p.model.sensor_effects.begin(), p.model.sensor_effects.end()}};
  for (size_t i = 1; i < p.data.imus.size(); ++i) {
    auto& effects = o.further_imus[p.data.imus[i]];
    if (const auto it = p.model.imus.find(p.data.imus[i]); it != p.model.imus.end())
      effects.insert(it->second.effects.begin(), it->second.effects.end());
  }
  return o;
}

bool FurtherImuEffect(const std::string& effect, const OtherEffects& other, std::string* imu, std::string* imu_effect) {
  const size_t dot = effect.find('.');
  if (dot == std::string::npos || !other.further_imus.count(effect.substr(0, dot))) return false;
  *imu = effect.substr(0, dot);
  *imu_effect = effect.substr(dot + 1);
  return true;
}

std::set<std::string> CameraErrorEffects(const PluginRegistry& registry, const Profile& p) {
  const auto e = registry.CreateCameraError(p.model.camera_error)->effects();
  return {e.begin(), e.end()};
}

std::set<std::string> ScoreTestableCameraEffects(const PluginRegistry& registry, const Profile& p,
                                                 std::vector<std::string>* why) {
  const auto error = registry.CreateCameraError(p.model.camera_error);
  std::set<std::string> out;
  for (const std::string& e : error->effects()) {
    const std::string reason = error->NotScoreTestable(e, p.estimation.camera);
    if (reason.empty()) out.insert(e);
    else if (why) why->push_back(reason);
  }
  return out;
}

void AddEffect(const std::string& effect, const std::set<std::string>& camera_effects, std::set<std::string>* imu,
               OtherEffects* other, const std::set<std::string>& sensor_effects) {
  std::string further, further_effect;
  if (effect == kTimeOffset) other->time_offset = true;
  else if (sensor_effects.count(SplitEffectName(effect).second)) other->sensor.insert(effect);  // "mag1.<effect>" too
  else if (FurtherImuEffect(effect, *other, &further, &further_effect)) other->further_imus[further].insert(further_effect);
  else if (camera_effects.count(SplitEffectName(effect).second)) other->camera.insert(effect);  // "cam1.<effect>" too
  else imu->insert(effect);
}

Profile ProfileWith(const Profile& base, const std::string& imu_model, const OtherEffects& other,
                    const std::set<std::string>& imu_effects, const PluginRegistry& registry, bool most_general) {
  Profile p = base;
  for (const auto& [name, effects] : other.further_imus) {
    ModelSection::FurtherImuModel& m = p.model.imus[name];
    m.imu_model = ModelWith(registry, effects, /*fewest=*/!most_general);
    m.effects.assign(effects.begin(), effects.end());
  }
  p.model.imu_model = imu_model;
  p.model.time_offset = other.time_offset;
  p.estimation.estimate_timeshift = other.time_offset;
  p.model.imu_effects.assign(imu_effects.begin(), imu_effects.end());
  p.model.camera_effects.assign(other.camera.begin(), other.camera.end());
  p.model.sensor_effects.assign(other.sensor.begin(), other.sensor.end());
  return p;
}

std::set<std::string> SensorPluginEffects(const PluginRegistry& registry) {
  std::set<std::string> out;
  for (const auto& name : registry.Names(PluginKind::kSensor))
    for (const auto& e : registry.CreateSensor(name)->effects()) out.insert(e);
  return out;
}

std::vector<EffectInfo> SensorStreamEffects(const Dataset& dataset, const PluginRegistry& registry) {
  std::vector<EffectInfo> out;
  for (const SensorStream& s : dataset.sensors) {
    const bool first = s.name == registry.SensorStreamPrefix(s.type) + "0";
    for (EffectInfo e : registry.CreateSensor(s.type)->DescribeEffects()) {
      if (!first) e.name = s.name + "." + e.name;
      e.parameters += " of " + s.name;
      out.push_back(std::move(e));
    }
  }
  return out;
}

}  // namespace vical

#pragma once
// Discovery's space of models: which registered IMU model has which effects, how an effect is added
// to a model (the time offset, the camera error's effects, the IMU model's), and the profile of
// the model that results.
#include <set>
#include <string>

#include "core/pipeline/profile.h"
#include "core/pipeline/registry.h"

namespace vical {

// The time offset, an effect of every model (model.time_offset), not of a plugin.
constexpr const char* kTimeOffset = "time-offset";
EffectInfo TimeOffsetInfo();

// The effects the registered IMU model `model` estimates.
std::set<std::string> ModelEffects(const PluginRegistry& registry, const std::string& model);
// The effects the profile's camera error can estimate.
std::set<std::string> CameraErrorEffects(const PluginRegistry& registry, const Profile& p);

// The registered IMU model with the fewest (fewest = true) or most effects that has all of `need`;
// ties go to the first name. Empty if none has them.
std::string ModelWith(const PluginRegistry& registry, const std::set<std::string>& need, bool fewest);

// The effects a model estimates beyond the IMU model's: the time offset and the camera error's.
struct OtherEffects {
  bool time_offset = false;
  std::set<std::string> camera;
};
OtherEffects OtherEffectsOf(const Profile& p);

// Adds `effect` to the model's effects: the time offset, the camera error's (`camera_effects`) or
// the IMU model's.
void AddEffect(const std::string& effect, const std::set<std::string>& camera_effects, std::set<std::string>* imu,
               OtherEffects* other);

// `base` with the IMU model and the effects given.
Profile ProfileWith(const Profile& base, const std::string& imu_model, const OtherEffects& other,
                    const std::set<std::string>& imu_effects);

}  // namespace vical

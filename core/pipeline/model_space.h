#pragma once
// Discovery's space of models: which registered IMU model has which effects, how an effect is added
// to a model (the time offset, the camera error's effects, the IMU model's), and the profile of
// the model that results.
#include <map>
#include <set>
#include <string>
#include <vector>

#include "core/data/dataset.h"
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
// Those of them a score test at their neutral value can see with the profile's options
// (CameraError::NotScoreTestable); `why`, if given, gets the reason for each of the others.
std::set<std::string> ScoreTestableCameraEffects(const PluginRegistry& registry, const Profile& p,
                                                 std::vector<std::string>* why = nullptr);

// The registered IMU model with the fewest (fewest = true) or most effects that has all of `need`;
// ties go to the first name. Empty if none has them.
std::string ModelWith(const PluginRegistry& registry, const std::set<std::string>& need, bool fewest);

// The effects a model estimates beyond the reference IMU model's: the time offset, the camera
// error's, and those of a rig's further IMUs (data.imus) by IMU name. A further IMU's effect is named
// "<imu>.<effect>" among discovery's candidates ("imu1.accel-axis-displacement"), as the groups of
// its variables are.
struct OtherEffects {
  bool time_offset = false;
  std::set<std::string> camera;
  std::map<std::string, std::set<std::string>> further_imus;
  std::set<std::string> sensor;  // of sensor plugins' streams (model.sensor_effects)
};
OtherEffects OtherEffectsOf(const Profile& p);

// The further IMU and its effect of a candidate named "<imu>.<effect>" for an IMU of `other`; false
// for another effect.
bool FurtherImuEffect(const std::string& effect, const OtherEffects& other, std::string* imu, std::string* imu_effect);

// Adds `effect` to the model's effects: the time offset, the camera error's (`camera_effects`), a
// further IMU's, a sensor plugin's (`sensor_effects`, plain names; "mag1.<effect>" too), or the
// reference IMU model's.
void AddEffect(const std::string& effect, const std::set<std::string>& camera_effects, std::set<std::string>* imu,
               OtherEffects* other, const std::set<std::string>& sensor_effects = {});

// Every registered sensor plugin's effects, by their plain names.
std::set<std::string> SensorPluginEffects(const PluginRegistry& registry);
// The effects of `dataset`'s sensor streams as profiles and discovery name them: plain for the first
// stream of its sensor type, "<stream>.<effect>" for the others (the groups of their variables).
std::vector<EffectInfo> SensorStreamEffects(const Dataset& dataset, const PluginRegistry& registry);

// `base` with the reference IMU model and the effects given; each further IMU gets the registered
// model with the fewest (or, with `most_general`, the most) effects that has its effects.
Profile ProfileWith(const Profile& base, const std::string& imu_model, const OtherEffects& other,
                    const std::set<std::string>& imu_effects, const PluginRegistry& registry, bool most_general = false);

}  // namespace vical

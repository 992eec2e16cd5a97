#pragma once
// The profile editor as plain data (no widget code): choices offered from the plugin registry
// (data sources, IMU models, camera errors, and the effects the chosen model and camera error can
// estimate, each with its description), validated by the code of `vical profile check`
// (CheckProfile), saved as YAML that `vical calibrate --profile` runs unchanged.
#include <cmath>
#include <string>
#include <vector>

#include "core/estimator/models.h"
#include "core/pipeline/profile.h"
#include "core/pipeline/registry.h"

namespace vical::ui {

struct PluginChoice {
  std::string name, description, origin;
};

class ProfileEditor {
 public:
  explicit ProfileEditor(PluginRegistry* registry);

  // The registered names of a kind, with their descriptions.
  std::vector<PluginChoice> Choices(PluginKind kind) const;
  // The effects the chosen IMU model and camera error can estimate (time-offset first).
  std::vector<EffectInfo> AvailableEffects() const;

  // The choices. An empty data path is allowed (the run gives --data).
  std::string data_path, data_source = "asl", camera = "cam0";
  std::string imu_model = "basic", camera_error = "corner";
  std::vector<std::string> effects = {"time-offset"};  // model.effects, time-offset included
  double reprojection_sigma_px = NAN;                  // NaN: the default

  // The YAML for these choices: what one writes by hand (only the keys chosen; the defaults stay
  // implicit). For a profile opened with Load, its other keys are kept: the effective YAML of the
  // file with these choices applied.
  std::string Yaml() const;
  // "" where `vical profile check` accepts Yaml() (and the data path, if given, exists); otherwise
  // its message, naming the key.
  std::string Validate() const;
  // What `vical profile check` prints: every value in effect, defaults included ("" if invalid).
  std::string EffectiveYaml() const;
  // Writes Yaml() to `path`; throws vical::Error with Validate()'s message where it is invalid.
  void Save(const std::string& path) const;
  // Takes the choices from a profile file (and keeps its other keys for Yaml()); throws naming the
  // file and key where it does not load.
  void Load(const std::string& path);

 private:
  // Checks `yaml` as a profile file would be checked; returns the profile.
  Profile Check(const std::string& yaml) const;

  PluginRegistry* registry_;
  bool loaded_ = false;
  Profile base_;  // the opened profile (Load)
};

}  // namespace vical::ui

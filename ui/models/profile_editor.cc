#include "ui/models/profile_editor.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/pipeline/controller.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace vical::ui {

namespace fs = std::filesystem;

ProfileEditor::ProfileEditor(PluginRegistry* registry) : registry_(registry) {}

std::vector<PluginChoice> ProfileEditor::Choices(PluginKind kind) const {
  std::vector<PluginChoice> out;
  for (const PluginInfo& p : registry_->List())
    if (p.kind == kind) out.push_back({p.name, p.description, p.origin});
  return out;
}

std::vector<EffectInfo> ProfileEditor::AvailableEffects() const {
  std::vector<EffectInfo> out = {{"time-offset", "timeshift_cam_imu [s]", "0",
                                  "camera and IMU disagree where the motion is fast: residuals follow the angular rate"}};
  try {
    for (const EffectInfo& e : registry_->CreateImuModel(imu_model)->DescribeEffects()) out.push_back(e);
    for (const EffectInfo& e : registry_->CreateCameraError(camera_error)->DescribeEffects()) out.push_back(e);
  } catch (const Error&) {
    // An unknown model or camera error offers no effects; Validate names it.
  }
  return out;
}

std::string ProfileEditor::Yaml() const {
  if (loaded_) {
    Profile p = base_;
    p.data.path = data_path;
    p.data.source = data_source;
    p.data.camera = camera;
    p.model.imu_model = imu_model;
    p.model.camera_error = camera_error;
    p.model.time_offset = false;
    p.model.imu_effects.clear();
    p.model.camera_effects.clear();
    for (const auto& e : effects) {
      if (e == "time-offset") p.model.time_offset = true;
      else p.model.imu_effects.push_back(e);  // split between model and camera error when loaded
    }
    if (std::isfinite(reprojection_sigma_px)) p.estimation.camera.sigma_px = reprojection_sigma_px;
    return ProfileToYaml(p);
  }
  std::ostringstream y;
  y << "schema_version: 1\n";
  y << "data:\n";
  y << "  source: " << data_source << "\n";
  if (!data_path.empty()) y << "  path: " << data_path << "\n";
  y << "  camera: " << camera << "\n";
  y << "model:\n";
  y << "  imu_model: " << imu_model << "\n";
  y << "  camera_error: " << camera_error << "\n";
  y << "  effects: [";
  for (size_t i = 0; i < effects.size(); ++i) y << (i ? ", " : "") << effects[i];
  y << "]\n";
  if (std::isfinite(reprojection_sigma_px)) y << "estimation:\n  reprojection_sigma_px: " << reprojection_sigma_px << "\n";
  return y.str();
}

Profile ProfileEditor::Check(const std::string& yaml) const {
  // The same code as `vical profile check`, on the text as it would be saved.
  const fs::path tmp = fs::temp_directory_path() / ("vical-profile-editor-" + std::to_string(::getpid()) + ".yaml");
  {
    std::ofstream out(tmp);
    out << yaml;
  }
  try {
    Profile p = CheckProfile(tmp.string(), registry_);
    fs::remove(tmp);
    return p;
  } catch (const Error& e) {
    fs::remove(tmp);
    // Messages name the file: here it is the profile being edited.
    std::string m = e.what();
    for (size_t at; (at = m.find(tmp.string())) != std::string::npos;) m.replace(at, tmp.string().size(), "profile");
    VICAL_THROW(m);
  }
}

std::string ProfileEditor::Validate() const {
  try {
    Check(Yaml());
    if (!data_path.empty() && !fs::exists(data_path)) return "data.path: " + data_path + " does not exist";
    return {};
  } catch (const Error& e) {
    return e.what();
  }
}

std::string ProfileEditor::EffectiveYaml() const {
  try {
    return ProfileToYaml(Check(Yaml()));
  } catch (const Error&) {
    return {};
  }
}

void ProfileEditor::Save(const std::string& path) const {
  const std::string problem = Validate();
  if (!problem.empty()) VICAL_THROW(path << ": not saved: " << problem);
  WriteFileAtomically(path, Yaml());
}

void ProfileEditor::Load(const std::string& path) {
  Profile p = ResolveEffects(LoadProfile(path), *registry_);
  base_ = p;
  loaded_ = true;
  data_path = p.data.path;
  data_source = p.data.source;
  camera = p.data.camera;
  imu_model = p.model.imu_model;
  camera_error = p.model.camera_error;
  effects.clear();
  if (p.model.time_offset) effects.push_back("time-offset");
  for (const auto& e : p.model.imu_effects) effects.push_back(e);
  for (const auto& e : p.model.camera_effects) effects.push_back(e);
  reprojection_sigma_px = p.estimation.camera.sigma_px;
}

}  // namespace vical::ui

#include "core/pipeline/registry.h"

#include <cctype>
#include <sstream>

#include "core/util/error.h"

namespace vical {

const char* PluginKindName(PluginKind kind) {
  switch (kind) {
    case PluginKind::kImuModel: return "imu model";
    case PluginKind::kCameraError: return "camera error";
    case PluginKind::kCameraModel: return "camera model";
    case PluginKind::kTarget: return "target";
    case PluginKind::kDataSource: return "data source";
    case PluginKind::kTargetDetector: return "target detector";
    case PluginKind::kDetectionOutput: return "detection output";
    case PluginKind::kCommand: return "command";
    case PluginKind::kSensor: return "sensor";
    case PluginKind::kImageRenderer: return "image renderer";
  }
  return "?";
}

void PluginRegistry::Record(PluginKind kind, const std::string& name, const std::string& description) {
  if (Has(kind, name)) VICAL_THROW(PluginKindName(kind) << " '" << name << "' is registered twice (" << origin_ << ")");
  infos_.push_back({kind, name, description, origin_});
}

void PluginRegistry::AddImuModel(const std::string& n, const std::string& d, ImuModelFactory f) {
  Record(PluginKind::kImuModel, n, d);
  imu_models_[n] = std::move(f);
}
void PluginRegistry::AddCameraError(const std::string& n, const std::string& d, CameraErrorFactory f) {
  Record(PluginKind::kCameraError, n, d);
  camera_errors_[n] = std::move(f);
}
void PluginRegistry::AddCameraModel(const std::string& n, const std::string& d, CameraModelFactory f) {
  Record(PluginKind::kCameraModel, n, d);
  camera_models_[n] = std::move(f);
}
void PluginRegistry::AddTarget(const std::string& n, const std::string& d, TargetFactory f) {
  Record(PluginKind::kTarget, n, d);
  targets_[n] = std::move(f);
}
void PluginRegistry::AddDataSource(const std::string& n, const std::string& d, DataSourceFactory f) {
  Record(PluginKind::kDataSource, n, d);
  data_sources_[n] = std::move(f);
}

void PluginRegistry::AddTargetDetector(const std::string& n, const std::string& d, TargetDetectorFactory f) {
  Record(PluginKind::kTargetDetector, n, d);
  detectors_[n] = std::move(f);
}

void PluginRegistry::AddDetectionOutput(const std::string& n, const std::string& d, DetectionOutputPlugin output) {
  if (!output.create) VICAL_THROW("detection output '" << n << "' has no factory (" << origin_ << ")");
  Record(PluginKind::kDetectionOutput, n, d);
  detection_outputs_.emplace_back(n, std::move(output));
}

void PluginRegistry::AddCommand(Command command) {
  if (command.name.empty() || command.name[0] == '-' || command.name.find(' ') != std::string::npos)
    VICAL_THROW("command name '" << command.name << "' is not a word (" << origin_ << ")");
  if (!command.run) VICAL_THROW("command '" << command.name << "' has nothing to run (" << origin_ << ")");
  Record(PluginKind::kCommand, command.name, command.description);
  commands_.push_back(std::move(command));
}

void PluginRegistry::AddSensor(const std::string& n, const std::string& d, const std::string& prefix, SensorFactory f) {
  if (!f) VICAL_THROW("sensor '" << n << "' has no factory (" << origin_ << ")");
  if (prefix.empty() || !std::isalpha(static_cast<unsigned char>(prefix[0])) ||
      prefix.find_first_not_of("abcdefghijklmnopqrstuvwxyz_") != std::string::npos)
    VICAL_THROW("sensor '" << n << "' (" << origin_ << "): its stream prefix '" << prefix
                           << "' must be lower-case letters (streams are named <prefix>0, <prefix>1, ...)");
  // The built-in streams: IMUs (imu0, imu1, ...) and cameras (cam0, ...).
  for (const char* builtin : {"imu", "cam"})
    if (prefix == builtin)
      VICAL_THROW("sensor '" << n << "' (" << origin_ << "): its stream prefix '" << prefix
                             << "' clashes with the built-in streams " << builtin << "0, " << builtin << "1, ...");
  for (const auto& [other, sensor] : sensors_)
    if (sensor.stream_prefix == prefix)
      VICAL_THROW("sensor '" << n << "' (" << origin_ << "): its stream prefix '" << prefix << "' is sensor '" << other
                             << "''s already (" << Origin(PluginKind::kSensor, other) << ")");
  Record(PluginKind::kSensor, n, d);
  sensors_[n] = {prefix, std::move(f)};
}

void PluginRegistry::AddImageRenderer(const std::string& n, const std::string& d, ImageRendererFactory f) {
  Record(PluginKind::kImageRenderer, n, d);
  renderers_[n] = std::move(f);
}

std::unique_ptr<ImageRenderer> PluginRegistry::CreateImageRenderer(const std::string& name, const CameraModelPtr& camera,
                                                                   const TargetPtr& target) const {
  const auto it = renderers_.find(name);
  if (it == renderers_.end()) Unknown(PluginKind::kImageRenderer, name);
  return it->second(camera, target);
}

std::unique_ptr<SensorModel> PluginRegistry::CreateSensor(const std::string& name) const {
  const auto it = sensors_.find(name);
  if (it == sensors_.end()) Unknown(PluginKind::kSensor, name);
  return it->second.create();
}

std::string PluginRegistry::SensorStreamPrefix(const std::string& name) const {
  const auto it = sensors_.find(name);
  if (it == sensors_.end()) Unknown(PluginKind::kSensor, name);
  return it->second.stream_prefix;
}

std::string PluginRegistry::Origin(PluginKind kind, const std::string& name) const {
  for (const auto& i : infos_)
    if (i.kind == kind && i.name == name) return i.origin;
  return {};
}

const Command& PluginRegistry::GetCommand(const std::string& name) const {
  for (const Command& c : commands_)
    if (c.name == name) return c;
  Unknown(PluginKind::kCommand, name);
}

std::vector<Command> PluginRegistry::Commands() const { return commands_; }

std::vector<std::pair<std::string, DetectionOutputPlugin>> PluginRegistry::DetectionOutputs() const {
  return detection_outputs_;
}

std::vector<std::string> PluginRegistry::Names(PluginKind kind) const {
  std::vector<std::string> names;
  for (const auto& i : infos_)
    if (i.kind == kind) names.push_back(i.name);
  return names;
}

bool PluginRegistry::Has(PluginKind kind, const std::string& name) const {
  for (const auto& i : infos_)
    if (i.kind == kind && i.name == name) return true;
  return false;
}

void PluginRegistry::Unknown(PluginKind kind, const std::string& name) const {
  std::ostringstream os;
  const auto names = Names(kind);
  for (size_t i = 0; i < names.size(); ++i) os << (i ? ", " : "") << names[i];
  VICAL_THROW("unknown " << PluginKindName(kind) << " '" << name << "' (known: "
                         << (names.empty() ? "none" : os.str()) << ")");
}

std::unique_ptr<ImuModel> PluginRegistry::CreateImuModel(const std::string& name) const {
  const auto it = imu_models_.find(name);
  if (it == imu_models_.end()) Unknown(PluginKind::kImuModel, name);
  return it->second();
}
std::unique_ptr<CameraError> PluginRegistry::CreateCameraError(const std::string& name) const {
  const auto it = camera_errors_.find(name);
  if (it == camera_errors_.end()) Unknown(PluginKind::kCameraError, name);
  return it->second();
}
CameraModelPtr PluginRegistry::CreateCameraModel(const KalibrCamera& camera) const {
  const std::string name = camera.camera_model + "-" + camera.distortion_model;
  const auto it = camera_models_.find(name);
  if (it == camera_models_.end()) Unknown(PluginKind::kCameraModel, name);
  return it->second(camera);
}
TargetPtr PluginRegistry::CreateTarget(const KalibrTarget& target) const {
  // The target's errors name its file (the plugins' own messages name only the key).
  try {
    const auto it = targets_.find(target.target_type);
    if (it == targets_.end()) Unknown(PluginKind::kTarget, target.target_type);
    return it->second(target);
  } catch (const Error& e) {
    const std::string message = e.what();
    if (target.path.empty() || message.find(target.path) != std::string::npos) throw;
    VICAL_THROW(target.path << ": " << message);
  }
}
std::unique_ptr<DataSource> PluginRegistry::CreateDataSource(const std::string& name) const {
  const auto it = data_sources_.find(name);
  if (it == data_sources_.end()) Unknown(PluginKind::kDataSource, name);
  return it->second();
}

std::unique_ptr<TargetDetector> PluginRegistry::CreateTargetDetector(const TargetPtr& target) const {
  VICAL_CHECK(target);
  const auto it = detectors_.find(target->name());
  if (it == detectors_.end()) Unknown(PluginKind::kTargetDetector, target->name());
  return it->second(target);
}

std::vector<PluginInfo> PluginRegistry::List() const { return infos_; }

}  // namespace vical

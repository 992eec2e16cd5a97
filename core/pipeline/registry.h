#pragma once
// Plugin registry keyed by the names used in profiles. Built-in plugins register explicitly from
// RegisterBuiltinPlugins() (plugins/register_builtins.h), never from static initialisers.
// Out-of-tree plugins are shared libraries exporting one versioned entry point (plugin_abi.h).
// Unknown names fail with the list of known names.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/data/data_source.h"
#include "core/diagnostics/detection_output.h"
#include "core/pipeline/command.h"
#include "core/estimator/models.h"
#include "core/estimator/sensor_model.h"
#include "core/io/kalibr_yaml.h"
#include "core/sensors/camera_model.h"
#include "core/sensors/detector.h"
#include "core/sensors/image_renderer.h"
#include "core/sensors/target.h"

namespace vical {

enum class PluginKind {
  kImuModel,
  kCameraError,
  kCameraModel,
  kTarget,
  kDataSource,
  kTargetDetector,
  kDetectionOutput,
  kCommand,
  kSensor,
  kImageRenderer
};
const char* PluginKindName(PluginKind kind);

// How `vical detect` offers a detection output: its options and how it is made from them.
struct DetectionOutputPlugin {
  std::vector<CommandOption> options;  // offered by `vical detect` ("--overlays N", "--video")
  // The output that the given options ("--overlays" -> "5", a flag -> "1") ask for, writing under
  // `out_dir`; nullptr where they ask for none. Throws vical::Error naming a bad option value.
  std::function<std::unique_ptr<DetectionOutput>(const std::map<std::string, std::string>& options,
                                                 const std::string& out_dir)>
      create;
};

struct PluginInfo {
  PluginKind kind;
  std::string name;
  std::string description;
  std::string origin = "built-in";  // or the shared library's path
};

class PluginRegistry {
 public:
  using ImuModelFactory = std::function<std::unique_ptr<ImuModel>()>;
  using CameraErrorFactory = std::function<std::unique_ptr<CameraError>()>;
  using CameraModelFactory = std::function<CameraModelPtr(const KalibrCamera&)>;
  using TargetFactory = std::function<TargetPtr(const KalibrTarget&)>;
  using DataSourceFactory = std::function<std::unique_ptr<DataSource>()>;
  using TargetDetectorFactory = std::function<std::unique_ptr<TargetDetector>(const TargetPtr&)>;
  using SensorFactory = std::function<std::unique_ptr<SensorModel>()>;
  // A renderer for one camera and target (it may precompute per camera, and is then called from
  // several threads at once).
  using ImageRendererFactory = std::function<std::unique_ptr<ImageRenderer>(const CameraModelPtr&, const TargetPtr&)>;

  void AddImuModel(const std::string& name, const std::string& description, ImuModelFactory f);
  void AddCameraError(const std::string& name, const std::string& description, CameraErrorFactory f);
  // Camera models are keyed "<camera_model>-<distortion_model>" (Kalibr's two keys).
  void AddCameraModel(const std::string& name, const std::string& description, CameraModelFactory f);
  void AddTarget(const std::string& name, const std::string& description, TargetFactory f);
  void AddDataSource(const std::string& name, const std::string& description, DataSourceFactory f);
  // Target detectors are keyed by the name of the target they detect ("aprilgrid", ...).
  void AddTargetDetector(const std::string& target_name, const std::string& description, TargetDetectorFactory f);
  void AddDetectionOutput(const std::string& name, const std::string& description, DetectionOutputPlugin output);
  void AddCommand(Command command);
  // A sensor plugin (core/estimator/sensor_model.h), keyed by the sensor_type its streams' YAML
  // names; its streams are named <stream_prefix><n> ("mag" -> mag0, mag1). The built-in streams'
  // names (imu, cam) and another sensor's prefix are refused, naming the plugin's origin.
  void AddSensor(const std::string& name, const std::string& description, const std::string& stream_prefix,
                 SensorFactory f);
  // An image renderer for the simulator (core/sensors/image_renderer.h), by the name a scenario's
  // camera.renderer gives.
  void AddImageRenderer(const std::string& name, const std::string& description, ImageRendererFactory f);

  // Each throws vical::Error "unknown <kind> 'x' (known: a, b, c)" for a name not registered.
  std::unique_ptr<ImuModel> CreateImuModel(const std::string& name) const;
  std::unique_ptr<CameraError> CreateCameraError(const std::string& name) const;
  CameraModelPtr CreateCameraModel(const KalibrCamera& camera) const;
  TargetPtr CreateTarget(const KalibrTarget& target) const;
  std::unique_ptr<DataSource> CreateDataSource(const std::string& name) const;
  std::unique_ptr<TargetDetector> CreateTargetDetector(const TargetPtr& target) const;
  const Command& GetCommand(const std::string& name) const;
  std::unique_ptr<SensorModel> CreateSensor(const std::string& name) const;
  std::unique_ptr<ImageRenderer> CreateImageRenderer(const std::string& name, const CameraModelPtr& camera,
                                                     const TargetPtr& target) const;
  std::string SensorStreamPrefix(const std::string& name) const;
  // Where a plugin came from ("built-in" or its library's path); "" for a name not registered.
  std::string Origin(PluginKind kind, const std::string& name) const;

  // In registration order.
  std::vector<Command> Commands() const;
  std::vector<std::pair<std::string, DetectionOutputPlugin>> DetectionOutputs() const;

  std::vector<PluginInfo> List() const;
  std::vector<std::string> Names(PluginKind kind) const;
  bool Has(PluginKind kind, const std::string& name) const;

  // Origin recorded for plugins added while loading a shared library.
  void set_current_origin(const std::string& origin) { origin_ = origin; }

 private:
  void Record(PluginKind kind, const std::string& name, const std::string& description);
  [[noreturn]] void Unknown(PluginKind kind, const std::string& name) const;
  std::map<std::string, ImuModelFactory> imu_models_;
  std::map<std::string, CameraErrorFactory> camera_errors_;
  std::map<std::string, CameraModelFactory> camera_models_;
  std::map<std::string, TargetFactory> targets_;
  std::map<std::string, DataSourceFactory> data_sources_;
  std::map<std::string, TargetDetectorFactory> detectors_;
  std::vector<std::pair<std::string, DetectionOutputPlugin>> detection_outputs_;
  std::vector<Command> commands_;
  struct Sensor {
    std::string stream_prefix;
    SensorFactory create;
  };
  std::map<std::string, Sensor> sensors_;
  std::map<std::string, ImageRendererFactory> renderers_;
  std::vector<PluginInfo> infos_;
  std::string origin_ = "built-in";
};

}  // namespace vical

#pragma once
// What every data source reads from Kalibr's YAML files: the cameras (camchain.yaml), the IMU noise
// (imu.yaml) and the target (target.yaml), each at the path the request gives or, by default, in
// the source's own folder. With request.cameras_only, imu.yaml is not read and the camchain's
// intrinsics are optional.
#include <filesystem>
#include <string>
#include <vector>

#include "core/data/data_source.h"
#include "core/io/kalibr_yaml.h"
#include "core/pipeline/registry.h"

namespace vical {

struct KalibrRig {
  std::string camchain_path, imu_path, target_path;
  KalibrImu imu;
  TargetPtr target;
  std::vector<KalibrCamera> cameras;
};

KalibrRig ReadKalibrRig(const DataSourceRequest& request, const std::filesystem::path& default_dir,
                        const PluginRegistry& registry);

// A camera stream without frames: model, prior extrinsics and time shift from the camchain.
CameraStream MakeCameraStream(const KalibrRig& rig, const KalibrCamera& camera, const PluginRegistry& registry);

// Keeps the frames within `window` (seconds from `t0_ns`, the first IMU sample).
void KeepWindow(const TimeWindow& window, int64_t t0_ns, std::vector<CameraFrame>* frames);
void KeepWindow(const TimeWindow& window, std::vector<ImuSample>* samples);

// Text for a detection cache key.
std::string WindowText(const TimeWindow& window);

}  // namespace vical

#include "plugins/data_sources/kalibr_rig.h"

#include <algorithm>
#include <sstream>

#include "core/util/error.h"

namespace vical {
namespace fs = std::filesystem;

KalibrRig ReadKalibrRig(const DataSourceRequest& request, const fs::path& default_dir, const PluginRegistry& registry) {
  KalibrRig rig;
  auto pick = [&](const std::string& given, const char* name) {
    return given.empty() ? (default_dir / name).string() : given;
  };
  rig.camchain_path = pick(request.camchain_yaml, "camchain.yaml");
  rig.imu_path = pick(request.imu_yaml, "imu.yaml");
  rig.target_path = pick(request.target_yaml, "target.yaml");
  if (!request.cameras_only) rig.imu = ReadKalibrImu(rig.imu_path);
  rig.target = registry.CreateTarget(ReadKalibrTarget(rig.target_path));
  rig.cameras = ReadKalibrCamchain(rig.camchain_path, /*require_intrinsics=*/!request.cameras_only);
  return rig;
}

CameraStream MakeCameraStream(const KalibrRig& rig, const KalibrCamera& kc, const PluginRegistry& registry) {
  CameraStream cam;
  cam.name = kc.name;
  try {
    cam.model = registry.CreateCameraModel(kc);
  } catch (const Error& e) {
    VICAL_THROW(rig.camchain_path << ": camera '" << kc.name << "': " << e.what()
                                  << (kc.intrinsics.empty() ? " (the camchain gives no intrinsics: this camera model's "
                                                              "plugin must start a camera calibration from none)"
                                                            : ""));
  }
  if (kc.T_cam_imu) cam.T_cam_imu = Pose::FromMatrix(*kc.T_cam_imu);
  cam.timeshift_cam_imu_s = kc.timeshift_cam_imu;
  cam.rostopic = kc.rostopic;
  return cam;
}

void KeepWindow(const TimeWindow& window, int64_t t0_ns, std::vector<CameraFrame>* frames) {
  if (window.all()) return;
  frames->erase(std::remove_if(frames->begin(), frames->end(),
                               [&](const CameraFrame& f) { return !window.Contains(f.t_ns, t0_ns); }),
                frames->end());
}

void KeepWindow(const TimeWindow& window, std::vector<ImuSample>* samples) {
  if (window.all() || samples->empty()) return;
  const int64_t t0 = samples->front().t_ns;
  samples->erase(std::remove_if(samples->begin(), samples->end(),
                                [&](const ImuSample& s) { return !window.Contains(s.t_ns, t0); }),
                 samples->end());
}

std::string WindowText(const TimeWindow& window) {
  if (window.all()) return "";
  std::ostringstream os;
  os << window.from_s << " " << window.to_s;
  return os.str();
}

}  // namespace vical

// Harness for results.json as `vical report` and the workbench read it.
#include <cmath>

#include "core/pipeline/results_reader.h"
#include "fuzz/harness.h"

namespace vical::fuzz {

void ResultsJson(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("results.json", data, size);
  ResultsFile f;
  if (!ExpectCleanError([&] { f = ReadResultsJson(path); }, {path})) return;
  if (f.has_calibration) {
    if (!f.T_cam_imu.allFinite()) Defect("a non-finite T_cam_imu was accepted");
    const Eigen::Matrix3d R = f.T_cam_imu.topLeftCorner<3, 3>();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6)
      Defect("a T_cam_imu that is not a rigid transform was accepted");
    if (!std::isfinite(f.timeshift_cam_imu_s)) Defect("a non-finite time offset was accepted");
  } else if (f.valid) {
    Defect("a valid result without a calibration was accepted");
  }
}

}  // namespace vical::fuzz

#pragma once
// Data source "asl": the ASL/EuRoC dataset folder of ../shared/formats.md with Kalibr's YAML files
// (camchain.yaml, imu.yaml, target.yaml) at its top and mav0/<sensor>/data.csv per sensor;
// detections come from mav0/camN/corners.csv (images are read in a later issue).
#include "core/data/data_source.h"
#include "core/pipeline/registry.h"

namespace vical {

class AslDataSource final : public DataSource {
 public:
  explicit AslDataSource(const PluginRegistry* registry) : registry_(registry) {}
  std::string name() const override { return "asl"; }
  Dataset Load(const DataSourceRequest& request) const override;

 private:
  const PluginRegistry* registry_;
};

// The readers, exposed for tests.
std::vector<ImuSample> ReadAslImuCsv(const std::string& path);
// Frames listed in data.csv (may be empty if `data_csv` does not exist) merged with corners.csv.
std::vector<CameraFrame> ReadAslCameraFrames(const std::string& data_csv, const std::string& corners_csv,
                                             const Target& target);

}  // namespace vical

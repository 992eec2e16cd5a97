#pragma once
// Data source "asl": the ASL/EuRoC dataset folder of ../shared/formats.md with Kalibr's YAML files
// (camchain.yaml, imu.yaml, target.yaml) at its top and mav0/<sensor>/data.csv per sensor;
// detections come from mav0/camN/corners.csv, or, where that is absent, from the target detector
// run on the images mav0/camN/data/<filename> listed in data.csv.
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
// Frames listed in data.csv, with the detections of `detector` in their images (in `image_dir`), on
// `threads` threads. Missing, undecodable or wrongly sized images leave their frame without
// corners and are named through `warn`.
std::vector<CameraFrame> DetectAslImages(const std::string& data_csv, const std::string& image_dir,
                                         const TargetDetector& detector, int width, int height,
                                         const WarningCallback& warn, int threads);
// Frames listed in data.csv (may be empty if `data_csv` does not exist) merged with corners.csv.
std::vector<CameraFrame> ReadAslCameraFrames(const std::string& data_csv, const std::string& corners_csv,
                                             const Target& target);

}  // namespace vical

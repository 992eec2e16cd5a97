#pragma once
// Data source "asl": the ASL/EuRoC dataset folder of ../shared/formats.md with Kalibr's YAML files
// (camchain.yaml, imu.yaml, target.yaml) at its top and mav0/<sensor>/data.csv per sensor;
// detections come from mav0/camN/corners.csv, or, where that is absent, from the target detector
// run on the images mav0/camN/data/<filename> listed in data.csv.
#include "core/data/clock_runs.h"
#include "core/data/data_source.h"
#include "core/pipeline/registry.h"
#include "plugins/data_sources/image_stream.h"

namespace vical {

class AslDataSource final : public DataSource {
 public:
  explicit AslDataSource(const PluginRegistry* registry) : registry_(registry) {}
  std::string name() const override { return "asl"; }
  Dataset Load(const DataSourceRequest& request) const override;

 private:
  const PluginRegistry* registry_;
};

// The readers, exposed for tests. Each refuses a repeated stamp. A stamp earlier than the previous
// one is refused too, unless `runs` is given: the rows are then returned in file order and `runs`
// says where each run of increasing stamps begins and ends (a clock that stepped back,
// core/data/clock_runs.h); within a run they are time-ordered.
std::vector<ImuSample> ReadAslImuCsv(const std::string& path, std::vector<ClockRun>* runs = nullptr);
// The images listed in data.csv (timestamp [ns], file name), time-ordered.
struct AslImage {
  int64_t t_ns = 0;
  std::string file;
};
std::vector<AslImage> ReadAslImageList(const std::string& data_csv, std::vector<ClockRun>* runs = nullptr);
// Hands over the listed images in order as files in `image_dir` (`list` must outlive it); a missing
// file is handed over with its problem ("listed in <listed_in> but missing").
ImageProducer ImageFileProducer(const std::vector<AslImage>& list, const std::string& image_dir,
                                const std::string& listed_in);
// Frames listed in data.csv (may be empty if `data_csv` does not exist) merged with corners.csv;
// with `runs`, data.csv's n-th run with corners.csv's n-th.
std::vector<CameraFrame> ReadAslCameraFrames(const std::string& data_csv, const std::string& corners_csv,
                                             const Target& target, std::vector<ClockRun>* runs = nullptr);
// The streams of sensor plugins in <mav0>: every <mav0>/<name>/sensor.yaml whose sensor_type is a
// registered sensor, with its data.csv in the layout the sensor declares, in name order. A stream's
// folder must be named <the sensor's stream prefix><n> ("mag0"). A sensor_type that is neither
// registered nor one of EuRoC's own (imu, camera, ...) is reported through `warn` (a plugin not
// loaded?) and not read. Samples outside `window` (from t0_ns) are left out.
std::vector<SensorStream> ReadAslSensorStreams(const std::string& mav0, const PluginRegistry& registry,
                                               const TimeWindow& window, int64_t t0_ns, const WarningCallback& warn);

}  // namespace vical

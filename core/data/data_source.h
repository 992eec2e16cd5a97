#pragma once
// Data source plugin interface: turns a recording (folder, bag, log) into a Dataset.
#include <functional>
#include <map>
#include <string>

#include "core/data/dataset.h"
#include "core/sensors/detector.h"
#include "core/sensors/image.h"
#include "core/util/progress.h"

namespace vical {

// Called for every decoded image with what the detector found in it (e.g. to draw overlays); from
// the detection worker threads, in no particular order. `index` is the frame's place in its stream.
using ImageCallback = std::function<void(const std::string& camera, size_t index, int64_t t_ns,
                                         const ImageView& image, const TargetDetection& detection)>;

struct DataSourceRequest {
  std::string path;  // folder or file
  // Kalibr's YAML files; empty: the source's default place (the folder's top, or beside the bag).
  std::string camchain_yaml, imu_yaml, target_yaml;
  // Bag topics by sensor name ("imu0", "cam0"); a sensor not named here takes the `rostopic` key
  // of its YAML file.
  std::map<std::string, std::string> topics;
  TimeWindow window;  // part of the recording to load, like Kalibr's --bag-from-to
  // A camera calibration's recording (vical calibrate-cameras): no IMU is read (no imu.yaml, no IMU
  // stream; Dataset::imu stays empty, windows count from the first camera frame) and the camchain
  // may leave out the intrinsics (the camera models start from their InitialParameters). Sources
  // that cannot read such recordings refuse them by name.
  bool cameras_only = false;
  // A rig's further IMUs by name (imu1, ...), each with the noise of <name>.yaml beside imu.yaml: the
  // ASL source reads mav0/<name>/data.csv, the rosbag source the topic of data.topics, the YAML's
  // rostopic or /<name>; sources that cannot read further IMUs refuse them by name.
  std::vector<std::string> more_imus;
  // Detections of image sources are cached in <detection_cache_dir>/<camera>/ (empty: no cache);
  // a cache made from the same images, target and detector is read instead of detecting again.
  std::string detection_cache_dir;
  bool redetect = false;  // ignore an existing cache
  size_t max_message_bytes = 16u << 20;  // message streams (LCM): larger messages are dropped
  ImageCallback on_image;
  ProgressCallback progress;
  WarningCallback warn;
  StopCheck stop;  // read between images of the detection pass: vical::Stopped, no cache written
};

class DataSource {
 public:
  virtual ~DataSource() = default;
  virtual std::string name() const = 0;
  virtual Dataset Load(const DataSourceRequest& request) const = 0;
};

}  // namespace vical

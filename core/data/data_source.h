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

// Which pixels of each image the detection pass keeps (the direct camera error's measurements,
// 2017 paper eq. 24): in images where the target was found, those inside the detected corners'
// hull (widened to the board's printed border) whose grey-level gradient exceeds the threshold,
// and their neighbours within `margin_px` (the edges move a little as the estimate does);
// saturated pixels are left out. An AprilGrid filling a 752x480 image has some 80,000 such pixels
// with a margin of 2; every one costs J*J*N samples per evaluation, so beyond `max_pixels` an
// evenly spread subset is kept (a diagonal lattice of pixels, every edge still sampled).
struct PixelCaptureOptions {
  bool enabled = false;
  double gradient_threshold = 12;  // tau [levels/px of an 8-bit image; x257 for 16-bit images]
  int margin_px = 1;
  double saturation = 254;         // levels at or above this (8-bit; x257 for 16-bit) are not used
  double hull_growth = 0.12;       // the hull widened by this fraction of its size about its centre
  // Per image. 2000: a 10 s chunk (200 frames of 752x480) calibrates in 37 s on a 2-core machine
  // (vical_bench_direct_calibration), 8000 took 170 s for no better extrinsics (their sigma is the
  // IMU's there).
  int max_pixels = 2000;
  void Check() const;
};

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
  PixelCaptureOptions pixel_capture;  // direct camera error: images are not cached then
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

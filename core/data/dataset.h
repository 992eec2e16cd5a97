#pragma once
// Measurements as loaded from a data source: time-sorted, int64 ns, one stream per sensor.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/geometry/pose.h"
#include "core/sensors/camera_model.h"
#include "core/sensors/target.h"

namespace vical {

struct ImuSample {
  int64_t t_ns = 0;
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();   // [rad/s]
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  // specific force [m/s^2]
};

// Continuous-time noise densities as in Kalibr's imu.yaml.
struct ImuNoise {
  double accelerometer_noise_density = 0;  // [m/s^2/sqrt(Hz)]
  double accelerometer_random_walk = 0;    // [m/s^3/sqrt(Hz)]
  double gyroscope_noise_density = 0;      // [rad/s/sqrt(Hz)]
  double gyroscope_random_walk = 0;        // [rad/s^2/sqrt(Hz)]
  double update_rate = 0;                  // [Hz]
  // The sensors' measurement ranges (vical's keys in imu.yaml, absent in Kalibr's; 0: not given):
  // samples at the limit are clipped and screening excludes them (core/data/screening.h).
  double gyroscope_range = 0;              // [rad/s]
  double accelerometer_range = 0;          // [m/s^2]
  // Discrete-time standard deviations of one sample: density * sqrt(rate).
  double accel_sigma() const;
  double gyro_sigma() const;
};

struct ImuStream {
  std::string name = "imu0";
  ImuNoise noise;
  std::vector<ImuSample> samples;
};

struct CornerObservation {
  int point_id = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // [px]
};

// A pixel kept of an image for the direct camera error (its grey level where the image's gradient
// is large, plugins/data_sources/pixel_capture.h): 8 bytes, all that is kept of the image.
struct FramePixel {
  uint16_t u = 0, v = 0;  // column, row
  float level = 0;        // grey level on the 8-bit scale (a 16-bit image's level / 257)
};

struct CameraFrame {
  int64_t t_ns = 0;  // camera clock
  std::vector<CornerObservation> corners;
  std::vector<FramePixel> pixels;  // only when the data source was asked to capture them
};

// How a camera's detections were obtained, when they came from images.
struct DetectionStats {
  bool from_cache = false;  // read from a detection cache instead of detecting
  std::string cache_dir;    // where the cache is (empty: none)
  int images = 0;           // images listed in the recording (within the time window)
  int skipped = 0;          // of those, not usable (missing, corrupt, wrong size, unsupported encoding)
  int with_target = 0;      // of those, frames where the detector accepted the target
  int tracked = 0;          // of those, frames found by following the previous frames
  double wall_s = 0;        // time spent decoding and detecting (0 when read from the cache)
  std::vector<std::string> problems;  // what made frames unusable, each naming its file or topic
  // Pixel capture (the direct camera error): of the pixels selected near the target's edges, those
  // at or above the saturation level (not kept), and the frames with any.
  long pixels_selected = 0, pixels_saturated = 0;
  int frames_saturated = 0;
};

struct CameraStream {
  std::string name = "cam0";
  CameraModelPtr model;
  std::vector<CameraFrame> frames;  // every listed frame, also those without detections
  std::optional<Pose> T_cam_imu;    // prior from camchain.yaml, if given
  std::optional<double> timeshift_cam_imu_s;
  std::optional<DetectionStats> detection;  // set when the corners were detected in images
  std::string rostopic;             // the camchain's, if given (written back by a camera calibration)
};

// What arrived on one channel of a message stream (LCM), and what of it was dropped and why.
struct ChannelStats {
  std::string channel;
  long received = 0, accepted = 0;
  long oversized = 0, malformed = 0, duplicates = 0, out_of_order = 0;
  long lost = 0;            // sequence numbers skipped
  long gaps = 0;            // time steps above 5x the usual period
  double largest_gap_s = 0;
  int64_t first_t_ns = 0, last_t_ns = 0;
  double rate_hz() const;   // accepted messages per second of their timestamps
  long dropped() const { return oversized + malformed + duplicates + out_of_order; }
};

// A stretch of the recording that no factor may use (screening, core/data/screening.h): the rig at
// rest for long, the target out of view, the IMU at its range limit. The IMU samples inside are not
// used, nor the camera frames whose factors would reach into it (CalibrationProblem).
struct DataExclusion {
  int64_t begin_ns = 0, end_ns = 0;  // [begin, end), IMU clock
  std::string kind;                  // "rest", "target-gap", "gyroscope-saturation", "accelerometer-saturation"
  std::string camera;                // the camera whose calibration it concerns (target-gap); empty: every camera
  std::string message;               // names the time range and what is left out
  bool Contains(int64_t t_ns) const { return t_ns >= begin_ns && t_ns < end_ns; }
  // Whether it applies to the calibration of `camera_name`.
  bool Concerns(const std::string& camera_name) const { return camera.empty() || camera == camera_name; }
};

// A frame the profile left out by hand (data.exclude_frames): gone from its camera's stream, kept
// here for the frame ledger.
struct ExcludedFrame {
  std::string camera;
  int64_t t_ns = 0;  // camera clock
  int corners = 0;
};

// The configuration of a sensor stream a sensor plugin reads (core/estimator/sensor_model.h): the
// keys of its YAML file (mav0/<name>/sensor.yaml in the ASL layout) as numbers or text. A nested
// list of numbers (a matrix) is flattened row by row. Errors name the file, line and key.
struct SensorConfig {
  std::string path;  // the file it came from (for messages)
  struct Value {
    std::vector<double> numbers;  // a number or a (nested) list of numbers
    std::string text;             // a string value
    bool is_text = false;
    int line = 0;                 // 1-based line of the key in `path`
  };
  std::map<std::string, Value> values;

  bool Has(const std::string& key) const { return values.count(key) > 0; }
  // Throws naming the file and key where it is absent, and the file, line and key where it is not a
  // number (a list of `size` numbers); `size` < 0: any length.
  double Number(const std::string& key) const;
  std::vector<double> Numbers(const std::string& key, int size = -1) const;
  std::string Text(const std::string& key) const;
  double NumberOr(const std::string& key, double fallback) const { return Has(key) ? Number(key) : fallback; }
  std::vector<double> NumbersOr(const std::string& key, const std::vector<double>& fallback) const {
    return Has(key) ? Numbers(key, static_cast<int>(fallback.size())) : fallback;
  }
  // "path:line" of a key ("path" where absent), for a plugin's own messages.
  std::string Where(const std::string& key) const;
};

// One sample of a sensor stream: its time on the sensor's clock and one value per field.
struct SensorSample {
  int64_t t_ns = 0;
  std::vector<double> values;
};

// A measurement stream of a sensor plugin (a magnetometer, a wheel encoder, ...): which plugin
// models it (its registered name, the YAML's sensor_type), the per-sample layout the plugin
// declares, its configuration and its samples in time order. Its clock: t_imu = t_ns + the
// stream's time offset (<name>.time_offset, estimated).
struct SensorStream {
  std::string name;                 // "mag0": its variables are named "mag0.<leaf>"
  std::string type;                 // the sensor plugin: "magnetometer"
  std::vector<std::string> fields;  // the columns after the timestamp, with units ("m_x [uT]")
  SensorConfig config;
  std::vector<SensorSample> samples;
};

struct Dataset {
  std::string source;  // folder or file it came from (for messages)
  ImuStream imu;                    // the reference IMU: the pose spline is its frame
  std::vector<ImuStream> more_imus;  // a rig's further IMUs (imu1, ...), each on its own clock
  std::vector<CameraStream> cameras;
  std::vector<SensorStream> sensors;  // streams of sensor plugins (magnetometers, ...)
  TargetPtr target;
  std::vector<ChannelStats> channels;  // message streams it came from (empty for files)
  double load_wall_s = 0;              // time the data source took to load it, detection included
  std::vector<DataExclusion> exclusions;  // from screening, in time order
  std::vector<ExcludedFrame> excluded_frames;  // by the profile (data.exclude_frames)
  // What loading left out and every fit must report (e.g. the part of a recording before a
  // backwards time jump); each names the file or topic and the time range.
  std::vector<std::string> notes;
};

// A part of a recording in seconds from its first IMU sample (Kalibr's --bag-from-to).
struct TimeWindow {
  double from_s = 0;
  double to_s = -1;  // < 0: to the end
  bool all() const { return from_s <= 0 && to_s < 0; }
  bool Contains(int64_t t_ns, int64_t t0_ns) const;
  void Check() const;  // throws for from_s < 0 or to_s <= from_s (with to_s >= 0)
};

// Checks a dataset for problems that make calibration impossible or unreliable, throwing
// vical::Error naming the stream and cause (non-monotonic time, non-overlapping ranges,
// corner ids outside the target, too few frames with detections).
struct DatasetCheckOptions {
  int min_frames_with_target = 10;  // frames with at least min_corners_per_frame corners
  int min_corners_per_frame = 6;
};
void CheckDataset(const Dataset& dataset, const DatasetCheckOptions& options = {});

}  // namespace vical

#pragma once
// Measurements as loaded from a data source: time-sorted, int64 ns, one stream per sensor.
#include <Eigen/Core>
#include <cstdint>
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

struct CameraFrame {
  int64_t t_ns = 0;  // camera clock
  std::vector<CornerObservation> corners;
};

struct CameraStream {
  std::string name = "cam0";
  CameraModelPtr model;
  std::vector<CameraFrame> frames;  // every listed frame, also those without detections
  std::optional<Pose> T_cam_imu;    // prior from camchain.yaml, if given
  std::optional<double> timeshift_cam_imu_s;
};

struct Dataset {
  std::string source;  // folder or file it came from (for messages)
  ImuStream imu;
  std::vector<CameraStream> cameras;
  TargetPtr target;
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

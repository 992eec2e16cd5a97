#pragma once
// Builds the estimator graph of the camera/IMU calibration (2013 paper, eq. 11; 2017 paper,
// eq. 2) from a dataset, an initial estimate and the chosen measurement models:
//   variables: pose spline knots, gyro and accelerometer bias knots, T_cam_imu (rotation,
//              translation), timeshift_cam_imu, gravity_target, and the IMU model's parameters;
//   factors:   one per camera frame (camera error), one gyroscope and one accelerometer factor
//              per IMU sample (IMU model), one random-walk factor per bias-spline segment;
//   none inside the dataset's exclusions (screening), the pose knots left without one held.
#include <set>
#include <string>

#include "core/data/dataset.h"
#include "core/estimator/graph.h"
#include "core/estimator/initializer.h"
#include "core/estimator/models.h"
#include "core/estimator/pose_spline.h"

namespace vical {

struct CalibrationOptions {
  int pose_spline_order = 6;             // 6: acceleration is a cubic (2013 paper, section IV)
  double pose_knots_per_second = 100.0;  // must resolve the motion's bandwidth
  int bias_spline_order = 4;             // cubic bias splines
  double bias_knots_per_second = 10.0;   // biases vary slowly; the random walk prior binds them
  double timeshift_padding_s = 0.03;     // time offset may move +- this from its initial value
  CameraErrorOptions camera;             // corner noise
  // The IMU's white-noise densities are the dataset's (imu.yaml) times these: the noise levels
  // estimated from the data (controller, estimate_noise) replace the YAML's through them.
  double gyro_noise_scale = 1, accel_noise_scale = 1;
  bool estimate_noise = true;            // estimate each sensor's noise from the fit and use it
  bool estimate_timeshift = true;        // effect "time-offset"
  std::set<std::string> fixed_groups;    // variable groups held constant (see README)
  void Check() const;
};

class CalibrationProblem {
 public:
  CalibrationProblem(const Dataset& dataset, int camera_index, const InitialEstimate& init,
                     const CalibrationOptions& options, ImuModel* imu_model,
                     CameraError* camera_error);
  CalibrationProblem(const CalibrationProblem&) = delete;
  CalibrationProblem& operator=(const CalibrationProblem&) = delete;

  EstimatorGraph& graph() { return graph_; }
  const EstimatorGraph& graph() const { return graph_; }
  const CalibrationVariables& variables() const { return vars_; }
  const PoseSpline& pose() const { return pose_; }
  PoseSpline* mutable_pose() { return &pose_; }
  UniformBSpline* mutable_gyro_bias() { return &gyro_bias_; }
  UniformBSpline* mutable_accel_bias() { return &accel_bias_; }
  const UniformBSpline& gyro_bias() const { return gyro_bias_; }
  const UniformBSpline& accel_bias() const { return accel_bias_; }

  Pose T_cam_imu() const;
  double timeshift_cam_imu_s() const { return *vars_.timeshift_cam_imu; }
  Eigen::Vector3d gravity_target() const { return Eigen::Map<const Eigen::Vector3d>(vars_.gravity_target); }

  int frames_used() const { return frames_used_; }
  int frames_skipped() const { return frames_skipped_; }
  int imu_samples_used() const { return imu_samples_used_; }
  int pose_knots_held() const { return pose_knots_held_; }  // without a measurement (exclusions)

 private:
  EstimatorGraph graph_;
  PoseSpline pose_;
  UniformBSpline gyro_bias_, accel_bias_;
  CalibrationVariables vars_;
  int frames_used_ = 0, frames_skipped_ = 0, imu_samples_used_ = 0, pose_knots_held_ = 0;
};

}  // namespace vical

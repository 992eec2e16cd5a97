#pragma once
// Builds the estimator graph of the camera/IMU calibration (2013 paper, eq. 11; 2017 paper,
// eq. 2) from a dataset, an initial estimate and the chosen measurement models:
//   variables: pose spline knots, gyro and accelerometer bias knots, T_cam_imu (rotation,
//              translation), timeshift_cam_imu, gravity_target, and the IMU model's parameters;
//   factors:   one per camera frame (camera error), one gyroscope and one accelerometer factor
//              per IMU sample (IMU model), one random-walk factor per bias-spline segment;
//   none inside the dataset's exclusions (screening), the pose knots left without one held.
// A rig's cameras share the pose spline (the IMU's trajectory), biases and gravity; each has its
// own T_cam_imu and time offset (one offset per clock where cameras share one), named with the
// camera's prefix (CalibrationVariables::camera_prefix) except for the first camera.
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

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
  // Corner noise of a rig's cameras by camera name (estimated per camera from the data); a camera
  // not listed has camera.sigma_px.
  std::map<std::string, double> camera_sigma_px;
  double CameraSigmaPx(const std::string& camera_name) const;
  // The same for the direct error's grey-level noise (a camera not listed has
  // camera.direct.sigma_levels): each camera's sensor has its own.
  std::map<std::string, double> camera_sigma_levels;
  double CameraSigmaLevels(const std::string& camera_name) const;
  // `camera` with that camera's corner and grey-level noise.
  CameraErrorOptions CameraOptions(const std::string& camera_name) const;
  // The white-noise densities of a rig's further IMUs are their YAML's times these, by factor kind
  // ("imu1.gyroscope", "imu1.accelerometer"; missing: 1), as gyro_noise_scale for the reference.
  std::map<std::string, double> imu_noise_scale;
  double ImuNoiseScale(const std::string& kind) const;
  void Check() const;
};

// One camera of the estimate.
struct RigCamera {
  int camera_index = 0;  // into Dataset::cameras
  InitialEstimate init;  // its frames' poses, initial T_cam_imu and time offset, rejected frames
  int clock = -1;        // the earlier camera (index into the rig) whose time offset it shares; -1: its own
};

// A further IMU of the estimate, rigidly mounted on the reference IMU (Dataset::imu), whose frame
// the pose spline carries: its own model instance, bias splines, mount T_i_b and clock.
struct RigImu {
  const ImuStream* stream = nullptr;  // its samples and noise
  ImuModel* model = nullptr;          // its own instance (a model holds its parameter blocks)
  Pose T_i_b;                         // initial mount: reference IMU coordinates -> this IMU's
  double time_offset_s = 0;           // initial clock offset: t_b = t_i + time_offset
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();  // initial
};

class CalibrationProblem {
 public:
  // The rig's first camera carries the names of ../shared/formats.md; gravity and the gyro bias
  // start from its initial estimate.
  CalibrationProblem(const Dataset& dataset, const std::vector<RigCamera>& cameras,
                     const CalibrationOptions& options, ImuModel* imu_model, CameraError* camera_error,
                     const std::vector<RigImu>& more_imus = {});
  // One camera.
  CalibrationProblem(const Dataset& dataset, int camera_index, const InitialEstimate& init,
                     const CalibrationOptions& options, ImuModel* imu_model,
                     CameraError* camera_error);
  CalibrationProblem(const CalibrationProblem&) = delete;
  CalibrationProblem& operator=(const CalibrationProblem&) = delete;

  EstimatorGraph& graph() { return graph_; }
  const EstimatorGraph& graph() const { return graph_; }
  const CalibrationVariables& variables() const { return cameras_.front().vars; }  // the first camera's
  int num_cameras() const { return static_cast<int>(cameras_.size()); }
  int camera_index(int k) const { return cameras_.at(k).camera_index; }  // into Dataset::cameras
  const CalibrationVariables& camera_variables(int k) const { return cameras_.at(k).vars; }
  const PoseSpline& pose() const { return pose_; }
  PoseSpline* mutable_pose() { return &pose_; }
  UniformBSpline* mutable_gyro_bias() { return &gyro_bias_; }
  UniformBSpline* mutable_accel_bias() { return &accel_bias_; }
  const UniformBSpline& gyro_bias() const { return gyro_bias_; }
  const UniformBSpline& accel_bias() const { return accel_bias_; }

  // Of the rig's camera k (the first by default).
  Pose T_cam_imu(int k = 0) const;
  double timeshift_cam_imu_s(int k = 0) const { return *cameras_.at(k).vars.timeshift_cam_imu; }
  Eigen::Vector3d gravity_target() const { return Eigen::Map<const Eigen::Vector3d>(variables().gravity_target); }

  int frames_used(int k = 0) const { return cameras_.at(k).frames_used; }
  int frames_skipped(int k = 0) const { return cameras_.at(k).frames_skipped; }
  int imu_samples_used() const { return imu_samples_used_; }
  // A rig's further IMUs (j from 1; 0 is the reference, which has no mount).
  int num_imus() const { return 1 + static_cast<int>(imus_.size()); }
  const CalibrationVariables& imu_variables(int j) const { return j == 0 ? variables() : imus_.at(j - 1)->vars; }
  Pose T_i_b(int j) const;
  double imu_time_offset_s(int j) const { return *imus_.at(j - 1)->vars.mount.time_offset; }
  int imu_samples_used(int j) const { return j == 0 ? imu_samples_used_ : imus_.at(j - 1)->samples_used; }
  int pose_knots_held() const { return pose_knots_held_; }  // without a measurement (exclusions)

 private:
  EstimatorGraph graph_;
  PoseSpline pose_;
  UniformBSpline gyro_bias_, accel_bias_;
  struct Camera {
    int camera_index = 0;
    CalibrationVariables vars;
    int frames_used = 0, frames_skipped = 0;
  };
  std::vector<Camera> cameras_;
  struct FurtherImu {  // held by pointer: the graph and the factors refer to its splines
    UniformBSpline gyro_bias, accel_bias;
    CalibrationVariables vars;
    int samples_used = 0;
  };
  std::vector<std::unique_ptr<FurtherImu>> imus_;
  int imu_samples_used_ = 0, pose_knots_held_ = 0;
};

}  // namespace vical

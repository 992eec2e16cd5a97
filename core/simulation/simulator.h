#pragma once
// The simulator: a dataset from a scenario, using the same measurement-model plugins as the
// estimator (ImuModel::Predict, CameraModel::Project) with white noise, bias random walks, pixel
// noise and a time offset. Part of the product: observability and Monte Carlo studies use it.
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>
#include <string>

#include "core/data/dataset.h"
#include "core/estimator/models.h"
#include "core/estimator/pose_spline.h"
#include "core/pipeline/registry.h"
#include "core/simulation/scenario.h"

namespace vical {

// The IMU's motion in the target frame, with exact derivatives.
class Trajectory {
 public:
  virtual ~Trajectory() = default;
  virtual double duration_s() const = 0;  // valid for t in [0, duration_s]
  virtual Pose T_target_imu(double t_s) const = 0;
  virtual ImuKinematics Kinematics(double t_s, const Eigen::Vector3d& g_target) const = 0;
};

// Sums of sinusoids (analytic derivatives).
class SinusoidTrajectory final : public Trajectory {
 public:
  SinusoidTrajectory(const TrajectoryOptions& options, const Pose& T_cam_imu, const Eigen::Vector3d& target_centre);
  struct State {
    Eigen::Vector3d phi, phi_dot, phi_ddot, p, p_dot, p_ddot;
  };
  State Evaluate(double t_s) const;
  double duration_s() const override { return std::numeric_limits<double>::infinity(); }
  Pose T_target_imu(double t_s) const override;
  ImuKinematics Kinematics(double t_s, const Eigen::Vector3d& g_target) const override;

 private:
  struct Sinusoid {
    double amplitude, omega, phase;  // a sin(w t + phase)
  };
  std::array<std::vector<Sinusoid>, 6> components_;  // phi x, y, z, p x, y, z
  // The motion's own time tau(t) with its first two derivatives: t itself but for the rests.
  void Warp(double t, double* tau, double* tau_dot, double* tau_ddot) const;
  std::vector<TrajectoryOptions::Rest> rests_;
  double ramp_s_ = 0.4;
  Eigen::Matrix3d R_base_;
  Eigen::Vector3d p0_;
};

// An order-6 pose spline fitted to user-given poses (time 0 = the first pose).
class SplineTrajectory final : public Trajectory {
 public:
  SplineTrajectory(const std::string& poses_csv, double knots_per_second);
  double duration_s() const override { return duration_s_; }
  Pose T_target_imu(double t_s) const override { return spline_.T_target_imu(t_s); }
  ImuKinematics Kinematics(double t_s, const Eigen::Vector3d& g_target) const override;

 private:
  PoseSpline spline_;
  double duration_s_ = 0;
};

std::unique_ptr<Trajectory> MakeTrajectory(const Scenario& scenario, const Eigen::Vector3d& target_centre);

// A rig's further camera in the truth.
struct CameraTruth {
  std::string name;
  Pose T_cam_imu;
  double timeshift_cam_imu_s = 0;
  double line_delay_s = 0;
  std::vector<double> intrinsics, distortion_coeffs;
  int frames = 0, frames_with_target = 0, corners = 0;
  std::vector<Pose> T_cam_target;                       // per frame (rendering)
  std::vector<std::vector<Pose>> T_cam_target_exposure;  // per frame, over the exposure (motion blur)
};

// A rig's further IMU in the truth.
struct ImuTruth {
  std::string name;
  Pose T_i_b;
  double time_offset_s = 0;
  std::string imu_model;
  ImuIntrinsics intrinsics;
  Eigen::Vector3d mean_gyro_bias = Eigen::Vector3d::Zero(), mean_accel_bias = Eigen::Vector3d::Zero();
  int samples = 0;
};

// The kinematics of an IMU mounted at T_i_b on the one whose kinematics `b` are (same instant):
// its orientation, angular velocity and acceleration, and the acceleration of its origin.
ImuKinematics MountedKinematics(const ImuKinematics& b, const Pose& T_i_b);

struct SimulationTruth {
  std::string scenario;
  int trial = 0;
  uint64_t seed = 0;
  Pose T_cam_imu;
  double timeshift_cam_imu_s = 0;
  double timeshift_drift = 0, line_delay_s = 0, target_scale = 1;
  std::vector<double> intrinsics, distortion_coeffs;  // the true camera's (camchain.yaml may differ)
  Eigen::Vector3d gravity_target = Eigen::Vector3d::Zero();
  std::string imu_model;
  ImuIntrinsics imu_intrinsics;
  Eigen::Vector3d mean_gyro_bias = Eigen::Vector3d::Zero(), mean_accel_bias = Eigen::Vector3d::Zero();
  double mean_angular_rate_deg_s = 0, mean_acceleration_m_s2 = 0;
  int frames = 0, frames_with_target = 0, corners = 0, imu_samples = 0;
  std::vector<Pose> T_cam_target;  // per camera frame (not in truth.json; for rendering)
  // Per camera frame with an exposure: T_cam_target at render_supersampling^2 evenly spaced instants
  // over it (motion blur).
  std::vector<std::vector<Pose>> T_cam_target_exposure;
  std::vector<CameraTruth> more_cameras;  // a rig's further cameras (truth.json "cameras")
  std::vector<ImuTruth> more_imus;        // a rig's further IMUs (truth.json "imus")
  // The sensor plugins' streams (truth.json "sensors"): name, plugin, the truth values it was
  // simulated with (the scenario's config with its truth over it).
  struct SensorTruth {
    std::string name, type;
    SensorConfig values;
    int samples = 0;
  };
  std::vector<SensorTruth> sensors;
};

// Simulates trial `trial` (noise seed = scenario.seed + trial, time offset entry trial mod n).
Dataset Simulate(const Scenario& scenario, const PluginRegistry& registry, int trial, SimulationTruth* truth);

// Writes the dataset folder of ../shared/formats.md and truth.json beside its data. A scenario
// whose camera.renderer names a plugin's renderer needs the registry holding it.
void WriteSimulation(const Scenario& scenario, const Dataset& dataset, const SimulationTruth& truth,
                     const std::string& dir, const PluginRegistry* registry = nullptr);
void WriteTruthJson(const SimulationTruth& truth, const std::string& path);
// The hot pixels of camera `c` (row-major indices into its width x height image; empty without
// camera.render_hot_pixels), the same in every image and every run of the scenario.
std::vector<size_t> HotPixels(const Scenario& scenario, size_t c, int width, int height);

}  // namespace vical

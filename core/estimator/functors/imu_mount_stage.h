#pragma once
// A further IMU of a rig, rigidly mounted on the reference IMU whose frame b the pose spline
// carries (Kalibr's multi-IMU calibration): its kinematics from the reference frame's.
//   T_i_b = (R_i_b, t_i_b) maps reference coordinates to IMU i's; IMU i's origin in the reference
//   frame is p = -R_i_b^T t_i_b.
//   omega_i = R_i_b omega_b,   omega_dot_i = R_i_b omega_dot_b,
//   f_i = R_i_b (f_b + omega_dot_b x p + omega_b x (omega_b x p))     (rigid-body acceleration at p)
// where f is the specific force at each IMU's origin in its own frame. Used as the middle stage of
// a further IMU's measurement (ChainedCost): pose spline state -> reference kinematics -> these ->
// the IMU model's sensor stage.
#include <ceres/autodiff_cost_function.h>

#include <Eigen/Geometry>
#include <memory>

#include "core/estimator/imu_intrinsics.h"

namespace vical {

template <typename T>
ImuFrameKinematics<T> MountedImuKinematics(const ImuFrameKinematics<T>& b, const T* q_i_b, const T* t_i_b) {
  const Eigen::Quaternion<T> q(q_i_b[3], q_i_b[0], q_i_b[1], q_i_b[2]);
  const Mat3<T> R_i_b = q.normalized().toRotationMatrix();
  const Vec3<T> p = -(R_i_b.transpose() * Eigen::Map<const Vec3<T>>(t_i_b));
  ImuFrameKinematics<T> i;
  i.omega = R_i_b * b.omega;
  i.omega_dot = R_i_b * b.omega_dot;
  i.f0 = R_i_b * (b.f0 + b.omega_dot.cross(p) + b.omega.cross(b.omega.cross(p)));
  return i;
}

// [f0, omega, omega_dot] of the reference frame (9), q_i_b (4, x y z w), t_i_b (3) ->
// [f0, omega, (omega_dot)] of IMU i (9 with the angular acceleration, 6 without).
template <bool kAngularAcceleration>
struct ImuMountStage {
  static constexpr int kOut = kAngularAcceleration ? 9 : 6;

  template <typename T>
  bool operator()(const T* kin, const T* q_i_b, const T* t_i_b, T* out) const {
    using V = Eigen::Map<const Vec3<T>>;
    const ImuFrameKinematics<T> b{V(kin), V(kin + 3), V(kin + 6)};
    const ImuFrameKinematics<T> i = MountedImuKinematics<T>(b, q_i_b, t_i_b);
    Eigen::Map<Vec3<T>> f0(out), omega(out + 3);
    f0 = i.f0;
    omega = i.omega;
    if (kAngularAcceleration) {
      Eigen::Map<Vec3<T>> omega_dot(out + 6);
      omega_dot = i.omega_dot;
    }
    return true;
  }

  static std::unique_ptr<ceres::CostFunction> Create() {
    return std::make_unique<ceres::AutoDiffCostFunction<ImuMountStage, kOut, 9, 4, 3>>(new ImuMountStage);
  }
};

// Sensor stages of the basic IMU model for a further IMU: [f0, omega] (6) and the bias (3) ->
// whitened residual of the gyroscope (omega + b_g - measured) or the accelerometer (f0 + b_a -
// measured).
template <bool kGyroscope>
struct BasicImuSensorStage {
  BasicImuSensorStage(const Eigen::Vector3d& measured, double sigma) : measured(measured), inv_sigma(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* kin, const T* bias, T* residual) const {
    const Eigen::Map<const Vec3<T>> value(kGyroscope ? kin + 3 : kin), b(bias);
    Eigen::Map<Vec3<T>> r(residual);
    r = (value + b - measured.cast<T>()) * T(inv_sigma);
    return true;
  }

  static std::unique_ptr<ceres::CostFunction> Create(const Eigen::Vector3d& measured, double sigma) {
    return std::make_unique<ceres::AutoDiffCostFunction<BasicImuSensorStage, 3, 6, 3>>(
        new BasicImuSensorStage(measured, sigma));
  }

  Eigen::Vector3d measured;
  double inv_sigma;
};

}  // namespace vical

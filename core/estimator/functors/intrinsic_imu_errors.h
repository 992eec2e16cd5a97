#pragma once
// Accelerometer and gyroscope measurements of the intrinsic and size-effect IMU models
// (core/estimator/imu_intrinsics.h). Inner costs for SplineFactor.
#include <ceres/autodiff_cost_function.h>

#include "core/estimator/imu_intrinsics.h"

namespace vical {

// Pose state {0, 1, 2} = [phi, p, phi_dot, p_dot, phi_ddot, p_ddot] (18).
inline constexpr int kPhi = 0, kPhiDot = 6, kPhiDdot = 12, kPDdot = 15;

// Blocks: pose state (18), b_a (3), g_target (3), M_a (6), r_y (3), r_z (3).
struct IntrinsicAccelerometerError {
  IntrinsicAccelerometerError(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref)
      : measured(measured), inv_sigma(1.0 / sigma), R_ref(R_ref) {}

  template <typename T>
  bool operator()(const T* pose, const T* bias, const T* gravity, const T* M_a, const T* r_y, const T* r_z,
                  T* residual) const {
    using V = Eigen::Map<const Vec3<T>>;
    const auto k = ComputeImuFrameKinematics<T>(R_ref, V(pose + kPhi), V(pose + kPhiDot), V(pose + kPhiDdot),
                                                V(pose + kPDdot), V(gravity));
    Eigen::Map<Vec3<T>> r(residual);
    r = (PredictAccelerometer<T>(k, M_a, V(r_y), V(r_z), V(bias)) - measured.cast<T>()) * T(inv_sigma);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref) {
    return new ceres::AutoDiffCostFunction<IntrinsicAccelerometerError, 3, 18, 3, 3, 6, 3, 3>(
        new IntrinsicAccelerometerError(measured, sigma, R_ref));
  }

  Eigen::Vector3d measured;
  double inv_sigma;
  Eigen::Matrix3d R_ref;
};

// Blocks: pose state (18), b_g (3), g_target (3), M_g (6), q_gyro_i (4), A (9, row-major).
struct IntrinsicGyroscopeError {
  IntrinsicGyroscopeError(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref)
      : measured(measured), inv_sigma(1.0 / sigma), R_ref(R_ref) {}

  template <typename T>
  bool operator()(const T* pose, const T* bias, const T* gravity, const T* M_g, const T* q_gyro_i, const T* A,
                  T* residual) const {
    using V = Eigen::Map<const Vec3<T>>;
    const Vec3<T> zero = Vec3<T>::Zero();  // angular acceleration does not enter the gyro model
    const auto k = ComputeImuFrameKinematics<T>(R_ref, V(pose + kPhi), V(pose + kPhiDot), zero, V(pose + kPDdot),
                                                V(gravity));
    Eigen::Map<Vec3<T>> r(residual);
    r = (PredictGyroscope<T>(k, M_g, q_gyro_i, A, V(bias)) - measured.cast<T>()) * T(inv_sigma);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref) {
    return new ceres::AutoDiffCostFunction<IntrinsicGyroscopeError, 3, 18, 3, 3, 6, 4, 9>(
        new IntrinsicGyroscopeError(measured, sigma, R_ref));
  }

  Eigen::Vector3d measured;
  double inv_sigma;
  Eigen::Matrix3d R_ref;
};

}  // namespace vical

#pragma once
// Accelerometer and gyroscope measurements of the intrinsic and size-effect IMU models
// (core/estimator/imu_intrinsics.h). Inner costs for SplineFactor.
#include <ceres/autodiff_cost_function.h>

#include "core/estimator/imu_intrinsics.h"

namespace vical {

// Blocks: [phi, phi_dot, phi_ddot, p_ddot] (12, from the pose spline), b_a (3), g_target (3),
// M_a (6), r_y (3), r_z (3).
struct IntrinsicAccelerometerError {
  IntrinsicAccelerometerError(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref)
      : measured(measured), inv_sigma(1.0 / sigma), R_ref(R_ref) {}

  template <typename T>
  bool operator()(const T* pose, const T* bias, const T* gravity, const T* M_a, const T* r_y, const T* r_z,
                  T* residual) const {
    using V = Eigen::Map<const Vec3<T>>;
    const Vec3<T> phi_ddot = V(pose + 6);
    const auto k = ComputeImuFrameKinematics<T>(R_ref, V(pose), V(pose + 3), &phi_ddot, V(pose + 9), V(gravity));
    Eigen::Map<Vec3<T>> r(residual);
    r = (PredictAccelerometer<T>(k, M_a, V(r_y), V(r_z), V(bias)) - measured.cast<T>()) * T(inv_sigma);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref) {
    return new ceres::AutoDiffCostFunction<IntrinsicAccelerometerError, 3, 12, 3, 3, 6, 3, 3>(
        new IntrinsicAccelerometerError(measured, sigma, R_ref));
  }

  Eigen::Vector3d measured;
  double inv_sigma;
  Eigen::Matrix3d R_ref;
};

// Blocks: [phi, phi_dot, p_ddot] (9, from the pose spline), b_g (3), g_target (3), M_g (6),
// q_gyro_i (4), A (9, row-major).
struct IntrinsicGyroscopeError {
  IntrinsicGyroscopeError(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref)
      : measured(measured), inv_sigma(1.0 / sigma), R_ref(R_ref) {}

  template <typename T>
  bool operator()(const T* pose, const T* bias, const T* gravity, const T* M_g, const T* q_gyro_i, const T* A,
                  T* residual) const {
    using V = Eigen::Map<const Vec3<T>>;
    // The angular acceleration does not enter the gyro model.
    const auto k = ComputeImuFrameKinematics<T>(R_ref, V(pose), V(pose + 3), nullptr, V(pose + 6), V(gravity));
    Eigen::Map<Vec3<T>> r(residual);
    r = (PredictGyroscope<T>(k, M_g, q_gyro_i, A, V(bias)) - measured.cast<T>()) * T(inv_sigma);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref) {
    return new ceres::AutoDiffCostFunction<IntrinsicGyroscopeError, 3, 9, 3, 3, 6, 4, 9>(
        new IntrinsicGyroscopeError(measured, sigma, R_ref));
  }

  Eigen::Vector3d measured;
  double inv_sigma;
  Eigen::Matrix3d R_ref;
};

}  // namespace vical

#pragma once
// Accelerometer measurement of the basic IMU model (2013 paper, eqs. 9a / 11c):
//   e = (R_target_imu(t)^T (a_target(t) - g_target) + b_a(t) - a_measured) / sigma_a,
//   R_target_imu = R_ref Exp(phi).
// Inner cost for SplineFactor: blocks [phi, p_ddot] (6, from the pose spline), [b_a] (3),
// gravity g_target (3).
#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "core/geometry/so3.h"

namespace vical {

// Specific force at the IMU origin, in the IMU frame.
template <typename T>
Vec3<T> SpecificForce(const Eigen::Matrix3d& R_ref, const Vec3<T>& phi, const Vec3<T>& a_target,
                      const Vec3<T>& g_target) {
  const Mat3<T> R_target_imu = R_ref.cast<T>() * ExpSO3<T>(phi);
  return R_target_imu.transpose() * (a_target - g_target);
}

struct AccelerometerError {
  AccelerometerError(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref)
      : measured(measured), inv_sigma(1.0 / sigma), R_ref(R_ref) {}

  template <typename T>
  bool operator()(const T* pose, const T* bias_p, const T* gravity_p, T* residual) const {
    const Eigen::Map<const Vec3<T>> phi(pose), a(pose + 3), b(bias_p), g(gravity_p);
    const Vec3<T> f = SpecificForce<T>(R_ref, phi, a, g);
    Eigen::Map<Vec3<T>> r(residual);
    r = (f + b - measured.cast<T>()) * T(inv_sigma);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& measured, double sigma,
                                     const Eigen::Matrix3d& R_ref) {
    return new ceres::AutoDiffCostFunction<AccelerometerError, 3, 6, 3, 3>(
        new AccelerometerError(measured, sigma, R_ref));
  }

  Eigen::Vector3d measured;
  double inv_sigma;
  Eigen::Matrix3d R_ref;
};

}  // namespace vical

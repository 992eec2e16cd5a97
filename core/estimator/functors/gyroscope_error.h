#pragma once
// Gyroscope measurement of the basic IMU model (2013 paper, eqs. 9b / 11e):
//   e = (omega_imu(t) + b_g(t) - omega_measured) / sigma_g,   omega_imu = J_r(phi) phi_dot.
// Inner cost for SplineFactor: blocks [phi, phi_dot] (6, from the pose spline), [b_g] (3).
#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "core/geometry/so3.h"

namespace vical {

struct GyroscopeError {
  GyroscopeError(const Eigen::Vector3d& measured, double sigma)
      : measured(measured), inv_sigma(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* pose, const T* bias, T* residual) const {
    const Eigen::Map<const Vec3<T>> phi(pose), phi_dot(pose + 3), b(bias);
    const Vec3<T> omega = BodyAngularVelocity<T>(phi, phi_dot);
    Eigen::Map<Vec3<T>> r(residual);
    r = (omega + b - measured.cast<T>()) * T(inv_sigma);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& measured, double sigma) {
    return new ceres::AutoDiffCostFunction<GyroscopeError, 3, 6, 3>(
        new GyroscopeError(measured, sigma));
  }

  Eigen::Vector3d measured;
  double inv_sigma;
};

}  // namespace vical

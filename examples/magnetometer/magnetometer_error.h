#pragma once
// The magnetometer's measurement model (one cost functor, templated on the scalar):
//
//   m = S_m (R_mag_imu R_imu_target(t + d) B_target) + b_m + n,     R_target_imu = R_ref Exp(phi)
//
// B_target    the earth's field, constant in the target frame [uT] (estimated)
// b_m         hard-iron offset [uT] (effect mag-hard-iron; neutral 0)
// S_m         soft iron: symmetric with trace 3 (effect mag-soft-iron; neutral identity). Its five
//             parameters are s = [S_xx, S_yy, S_xy, S_xz, S_yz], S_zz = 3 - S_xx - S_yy. The
//             overall gain of a magnetometer cannot be told from the field's magnitude (S and B
//             enter as a product), so the trace is fixed and |B_target| carries the gain.
// R_mag_imu   the magnetometer's axes from the IMU's (effect mag-alignment; neutral identity),
//             a quaternion (x, y, z, w)
// d           the stream's time offset, t_imu = t_mag + d (vical's, on the shifted spline term)
//
// Inner cost for SplineFactor: [phi] (3, the pose spline at t + d), then the static blocks
// B_target (3), b_m (3), s (5), q_mag_imu (4). Residual (m_predicted - m_measured) / sigma.
#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/geometry/so3.h"

namespace vical_magnetometer {

template <typename T>
Eigen::Matrix<T, 3, 3> SoftIron(const T* s) {
  Eigen::Matrix<T, 3, 3> S;
  S << s[0], s[2], s[3],  //
      s[2], s[1], s[4],   //
      s[3], s[4], T(3) - s[0] - s[1];
  return S;
}

// The noise-free measurement: what the factor compares with the sample, and what the simulator
// records (before its noise).
template <typename T>
Eigen::Matrix<T, 3, 1> PredictField(const Eigen::Matrix3d& R_ref, const T* phi, const T* B_target, const T* b,
                                    const T* s, const T* q_mag_imu) {
  const Eigen::Matrix<T, 3, 1> phi_v(phi[0], phi[1], phi[2]);
  const Eigen::Matrix<T, 3, 3> R_target_imu = R_ref.cast<T>() * vical::ExpSO3<T>(phi_v);
  const Eigen::Quaternion<T> q(q_mag_imu[3], q_mag_imu[0], q_mag_imu[1], q_mag_imu[2]);
  const Eigen::Matrix<T, 3, 1> B(B_target[0], B_target[1], B_target[2]);
  const Eigen::Matrix<T, 3, 1> field_mag = q.toRotationMatrix() * (R_target_imu.transpose() * B);
  return SoftIron<T>(s) * field_mag + Eigen::Matrix<T, 3, 1>(b[0], b[1], b[2]);
}

struct MagnetometerError {
  MagnetometerError(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref)
      : measured(measured), inv_sigma(1.0 / sigma), R_ref(R_ref) {}

  template <typename T>
  bool operator()(const T* phi, const T* B_target, const T* b, const T* s, const T* q, T* residual) const {
    const Eigen::Matrix<T, 3, 1> m = PredictField<T>(R_ref, phi, B_target, b, s, q);
    for (int i = 0; i < 3; ++i) residual[i] = (m[i] - T(measured[i])) * T(inv_sigma);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref) {
    return new ceres::AutoDiffCostFunction<MagnetometerError, 3, 3, 3, 3, 5, 4>(
        new MagnetometerError(measured, sigma, R_ref));
  }

  Eigen::Vector3d measured;
  double inv_sigma;
  Eigen::Matrix3d R_ref;
};

}  // namespace vical_magnetometer

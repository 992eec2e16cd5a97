#pragma once
// The IMU intrinsics of the 2017 paper (section II-G, eqs. 35-40) in the form of
// ../shared/formats.md, templated on the scalar so that the factors and the simulator share them:
//   accel = M_a f + b_a,  f_i = e_i . (R_imu_target (a_target - g_target) + w_dot x r_i + w x (w x r_i))
//   gyro  = M_g C_gyro_i w + A C_gyro_i f_0 + b_g,   f_0 the specific force at the IMU origin,
// with r_x = 0 (the IMU frame is the x accelerometer's), M_a and M_g lower triangular (scales on
// the diagonal, misalignments below it) and A the full g-sensitivity matrix.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/geometry/so3.h"

namespace vical {

// Lower-triangular matrix from its 6 parameters [m_xx, m_yy, m_zz, m_yx, m_zx, m_zy].
template <typename T>
Mat3<T> LowerTriangular(const T* m) {
  Mat3<T> M;
  M << m[0], T(0), T(0), m[3], m[1], T(0), m[4], m[5], m[2];
  return M;
}

inline Eigen::Matrix<double, 6, 1> LowerTriangularParameters(const Eigen::Matrix3d& M) {
  Eigen::Matrix<double, 6, 1> m;
  m << M(0, 0), M(1, 1), M(2, 2), M(1, 0), M(2, 0), M(2, 1);
  return m;
}

// Kinematic quantities in the IMU frame, from the spline state.
template <typename T>
struct ImuFrameKinematics {
  Vec3<T> f0;         // specific force at the IMU origin
  Vec3<T> omega;      // angular velocity
  Vec3<T> omega_dot;  // angular acceleration
};

// phi_ddot may be null when the angular acceleration is not needed (omega_dot is then zero).
template <typename T>
ImuFrameKinematics<T> ComputeImuFrameKinematics(const Eigen::Matrix3d& R_ref, const Vec3<T>& phi,
                                                const Vec3<T>& phi_dot, const Vec3<T>* phi_ddot,
                                                const Vec3<T>& a_target, const Vec3<T>& g_target) {
  ImuFrameKinematics<T> k;
  const Mat3<T> R_target_imu = R_ref.cast<T>() * ExpSO3<T>(phi);
  k.f0 = R_target_imu.transpose() * (a_target - g_target);
  k.omega = BodyAngularVelocity<T>(phi, phi_dot);
  k.omega_dot = phi_ddot ? BodyAngularAcceleration<T>(phi, phi_dot, *phi_ddot) : Vec3<T>(Vec3<T>::Zero());
  return k;
}

// Specific force sensed by each axis with its lever arm (eq. 35), before M_a and bias.
template <typename T>
Vec3<T> AxisSpecificForces(const ImuFrameKinematics<T>& k, const Vec3<T>& r_y, const Vec3<T>& r_z) {
  const Vec3<T> fy = k.f0 + k.omega_dot.cross(r_y) + k.omega.cross(k.omega.cross(r_y));
  const Vec3<T> fz = k.f0 + k.omega_dot.cross(r_z) + k.omega.cross(k.omega.cross(r_z));
  return Vec3<T>(k.f0.x(), fy.y(), fz.z());
}

template <typename T>
Vec3<T> PredictAccelerometer(const ImuFrameKinematics<T>& k, const T* M_a6, const Vec3<T>& r_y,
                             const Vec3<T>& r_z, const Vec3<T>& b_a) {
  return LowerTriangular<T>(M_a6) * AxisSpecificForces<T>(k, r_y, r_z) + b_a;
}

// q_gyro_i: the rotation C_gyro_i as an Eigen quaternion (x, y, z, w).
template <typename T>
Vec3<T> PredictGyroscope(const ImuFrameKinematics<T>& k, const T* M_g6, const T* q_gyro_i, const T* A9,
                         const Vec3<T>& b_g) {
  const Eigen::Quaternion<T> q(q_gyro_i[3], q_gyro_i[0], q_gyro_i[1], q_gyro_i[2]);
  const Mat3<T> C = q.normalized().toRotationMatrix();
  const Eigen::Map<const Eigen::Matrix<T, 3, 3, Eigen::RowMajor>> A(A9);
  return LowerTriangular<T>(M_g6) * (C * k.omega) + A * (C * k.f0) + b_g;
}

}  // namespace vical

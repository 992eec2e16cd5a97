#pragma once
// Rotation helpers, templated on the scalar so that they serve both double code and Ceres jets.
//
// Orientation parametrisation (the 2013/2017 papers, section II-D): a rotation vector phi with
// R = Exp(phi). Time derivatives of a rotation-vector curve phi(t) map to the body-frame angular
// velocity and acceleration through the right Jacobian J_r(phi):
//   omega_body     = J_r(phi) phi_dot                                     (paper eq. 33, body frame)
//   omega_dot_body = J_r(phi) phi_ddot + (d/dt J_r(phi)) phi_dot         (exact; eq. 34 drops the
//                                                                          second term)
// The coefficient functions of J_r are written in s = |phi|^2 so that they are smooth at zero
// for jets too (a Taylor series below s < kSmallAngleSq).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace vical {

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Mat3 = Eigen::Matrix<T, 3, 3>;

template <typename T>
Mat3<T> Hat(const Vec3<T>& v) {
  Mat3<T> m;
  m << T(0), -v.z(), v.y(), v.z(), T(0), -v.x(), -v.y(), v.x(), T(0);
  return m;
}

namespace so3_internal {
constexpr double kSmallAngleSq = 1e-2;  // below this |phi|^2 the series are used

// Coefficients of Exp and J_r as functions of s = theta^2:
//   c(s) = sin(theta)/theta, a(s) = (1 - cos(theta))/theta^2, b(s) = (theta - sin(theta))/theta^3
// and the derivatives a'(s) = da/ds, b'(s) = db/ds.
template <typename T>
struct Coefficients {
  T c, a, b, da, db;
};

template <typename T>
Coefficients<T> Compute(const T& s) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  Coefficients<T> k;
  if (s < T(kSmallAngleSq)) {
    const T s2 = s * s, s3 = s2 * s, s4 = s3 * s;
    k.c = T(1) - s / 6.0 + s2 / 120.0 - s3 / 5040.0 + s4 / 362880.0;
    k.a = T(0.5) - s / 24.0 + s2 / 720.0 - s3 / 40320.0 + s4 / 3628800.0;
    k.b = T(1.0 / 6.0) - s / 120.0 + s2 / 5040.0 - s3 / 362880.0 + s4 / 39916800.0;
    k.da = T(-1.0 / 24.0) + s / 360.0 - s2 / 13440.0 + s3 / 907200.0;
    k.db = T(-1.0 / 120.0) + s / 2520.0 - s2 / 120960.0 + s3 / 9979200.0;
  } else {
    const T theta = sqrt(s);
    const T st = sin(theta), ct = cos(theta);
    k.c = st / theta;
    k.a = (T(1) - ct) / s;
    k.b = (theta - st) / (s * theta);
    k.da = (theta * st - T(2) * (T(1) - ct)) / (T(2) * s * s);
    k.db = ((T(1) - ct) * theta - T(3) * (theta - st)) / (T(2) * s * s * theta);
  }
  return k;
}
}  // namespace so3_internal

// R = Exp(phi) (Rodrigues).
template <typename T>
Mat3<T> ExpSO3(const Vec3<T>& phi) {
  const auto k = so3_internal::Compute<T>(phi.squaredNorm());
  const Mat3<T> W = Hat<T>(phi);
  return Mat3<T>::Identity() + k.c * W + k.a * W * W;
}

// Right Jacobian: Exp(phi + d) ~= Exp(phi) Exp(J_r(phi) d).
template <typename T>
Mat3<T> RightJacobianSO3(const Vec3<T>& phi) {
  const auto k = so3_internal::Compute<T>(phi.squaredNorm());
  const Mat3<T> W = Hat<T>(phi);
  return Mat3<T>::Identity() - k.a * W + k.b * W * W;
}

// Body-frame angular velocity of R(t) = R0 Exp(phi(t)).
template <typename T>
Vec3<T> BodyAngularVelocity(const Vec3<T>& phi, const Vec3<T>& phi_dot) {
  return RightJacobianSO3<T>(phi) * phi_dot;
}

// Body-frame angular acceleration of R(t) = R0 Exp(phi(t)), exact (includes dJ_r/dt).
// With J_r = I - a W + b W^2 (W = [phi]x) and [phi_dot]x phi_dot = 0:
//   d/dt(J_r) phi_dot = -a_dot (phi x phi_dot) + b_dot phi x (phi x phi_dot)
//                       + b phi_dot x (phi x phi_dot),      a_dot = a'(s) 2 phi.phi_dot, etc.
template <typename T>
Vec3<T> BodyAngularAcceleration(const Vec3<T>& phi, const Vec3<T>& phi_dot,
                                const Vec3<T>& phi_ddot) {
  const auto k = so3_internal::Compute<T>(phi.squaredNorm());
  const Mat3<T> W = Hat<T>(phi);
  const Mat3<T> Jr = Mat3<T>::Identity() - k.a * W + k.b * W * W;
  const T s_dot = T(2) * phi.dot(phi_dot);
  const Vec3<T> u = phi.cross(phi_dot);
  return Jr * phi_ddot - (k.da * s_dot) * u + (k.db * s_dot) * phi.cross(u) +
         k.b * phi_dot.cross(u);
}

// Log of a rotation matrix (double only), angle in [0, pi].
inline Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

// Angle of a rotation in radians.
inline double RotationAngle(const Eigen::Matrix3d& R) { return LogSO3(R).norm(); }

// Re-orthonormalises a nearly orthonormal matrix.
inline Eigen::Matrix3d Orthonormalize(const Eigen::Matrix3d& R) {
  return Eigen::Quaterniond(R).normalized().toRotationMatrix();
}

}  // namespace vical

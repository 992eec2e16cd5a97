#include "core/geometry/manifolds.h"

#include <Eigen/Geometry>
#include <cmath>

namespace vical {
namespace {

Eigen::Quaterniond ExpQuaternion(const Eigen::Vector3d& d) {
  const double angle = d.norm();
  if (angle < 1e-12) return Eigen::Quaterniond(1.0, 0.5 * d.x(), 0.5 * d.y(), 0.5 * d.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, d / angle));
}

}  // namespace

bool RotationManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const Eigen::Map<const Eigen::Quaterniond> q(x);
  const Eigen::Map<const Eigen::Vector3d> d(delta);
  Eigen::Map<Eigen::Quaterniond> out(x_plus_delta);
  out = (ExpQuaternion(d) * q).normalized();
  return true;
}

// d/d(delta) of Exp(delta) * q at delta = 0, with Exp(d) ~ (w=1, v=d/2):
//   v' = q.v + q.w d/2 + (d/2) x q.v,   w' = q.w - (d/2).q.v
bool RotationManifold::PlusJacobian(const double* x, double* jacobian) const {
  const double qx = x[0], qy = x[1], qz = x[2], qw = x[3];
  Eigen::Map<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>> J(jacobian);
  J << qw, qz, -qy,   //
      -qz, qw, qx,    //
      qy, -qx, qw,    //
      -qx, -qy, -qz;  //
  J *= 0.5;
  return true;
}

bool RotationManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  const Eigen::Map<const Eigen::Quaterniond> qy(y), qx(x);
  Eigen::Quaterniond dq = qy * qx.conjugate();
  if (dq.w() < 0) dq.coeffs() = -dq.coeffs();
  const Eigen::AngleAxisd aa(dq);
  Eigen::Map<Eigen::Vector3d> out(y_minus_x);
  out = aa.angle() * aa.axis();
  return true;
}

// The left inverse of PlusJacobian: P^T P = I/4 for a unit quaternion, so M = 4 P^T.
bool RotationManifold::MinusJacobian(const double* x, double* jacobian) const {
  double P[12];
  PlusJacobian(x, P);
  Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> M(jacobian);
  M = 4.0 * Eigen::Map<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>>(P).transpose();
  return true;
}

}  // namespace vical

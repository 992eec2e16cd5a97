#pragma once
// The Ceres manifolds vical uses for its parameter blocks, in one place so that tests check their
// invariants and every layer agrees on the tangent-space conventions:
//  - RotationManifold: a unit quaternion in Eigen storage order (x, y, z, w) with a left
//    perturbation in radians, q (+) d = Exp(d) * q. A rotation sigma of R_a_b is therefore an
//    angle about the axes of frame a. (Ceres' own quaternion manifolds use half-angle tangents.)
//  - directions with a fixed norm (gravity) use ceres::SphereManifold<3>, which keeps the norm.
#include <memory>

#include <ceres/manifold.h>
#include <ceres/sphere_manifold.h>

namespace vical {

class RotationManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 4; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

inline std::unique_ptr<ceres::Manifold> MakeRotationManifold() {
  return std::make_unique<RotationManifold>();
}

inline std::unique_ptr<ceres::Manifold> MakeFixedNormManifold() {
  return std::make_unique<ceres::SphereManifold<3>>();
}

}  // namespace vical

#pragma once
// Random-walk prior on a bias spline (2013 paper, eqs. 11g-11j; 2017 paper, eqs. 38-42):
//   J_b = 1/2 * integral over one segment of b_dot(t)^T Q^-1 b_dot(t) dt,  Q = sigma_rw^2 I,
// written exactly as 1/2 |r|^2 with r = (1/sigma_rw) Lambda^(1/2) V^T c, where
//   G = integral_0^1 B'(u) B'(u)^T du / dt = V Lambda V^T
// is the Gram matrix of the derivative basis on one segment and c the segment's k knots
// (per dimension). The residual is linear in the knots; its Jacobian is constant.
#include <ceres/cost_function.h>

#include <Eigen/Core>

#include "core/spline/uniform_bspline.h"

namespace vical {

class BiasRandomWalkError final : public ceres::CostFunction {
 public:
  // `spline` supplies order, dimension and knot spacing; sigma_rw is the continuous-time random
  // walk density [unit/s/sqrt(Hz)].
  BiasRandomWalkError(const UniformBSpline& spline, double sigma_rw);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  // Square-root information of one segment: rows = order, cols = order (per dimension).
  const Eigen::MatrixXd& sqrt_information() const { return L_; }

 private:
  int order_, dim_;
  Eigen::MatrixXd L_;  // r_dim = L_ * c_dim
};

}  // namespace vical

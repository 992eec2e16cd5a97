#include "core/estimator/functors/bias_random_walk_error.h"

#include <Eigen/Eigenvalues>

namespace vical {

BiasRandomWalkError::BiasRandomWalkError(const UniformBSpline& spline, double sigma_rw)
    : order_(spline.order()), dim_(spline.dim()) {
  const int k = order_;
  const Eigen::MatrixXd& M = spline.blending_matrix();
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(k, k);
  // Exact integral of products of polynomials: B'_i(u) = sum_n n M(i,n) u^(n-1).
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) {
      double s = 0;
      for (int n = 1; n < k; ++n)
        for (int m = 1; m < k; ++m) s += n * M(i, n) * m * M(j, m) / (n + m - 1);
      G(i, j) = s;
    }
  G /= spline.dt_s();  // d/dt = (1/dt) d/du and dt = dt du
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G);
  const Eigen::VectorXd lambda = es.eigenvalues().cwiseMax(0.0);
  L_ = lambda.cwiseSqrt().asDiagonal() * es.eigenvectors().transpose() / sigma_rw;
  set_num_residuals(k * dim_);
  for (int i = 0; i < k; ++i) mutable_parameter_block_sizes()->push_back(dim_);
}

bool BiasRandomWalkError::Evaluate(double const* const* parameters, double* residuals,
                                   double** jacobians) const {
  const int k = order_, D = dim_;
  // Residual layout: r[a * k + row] for dimension a.
  for (int a = 0; a < D; ++a)
    for (int row = 0; row < k; ++row) {
      double s = 0;
      for (int i = 0; i < k; ++i) s += L_(row, i) * parameters[i][a];
      residuals[a * k + row] = s;
    }
  if (jacobians) {
    for (int i = 0; i < k; ++i) {
      if (!jacobians[i]) continue;
      double* J = jacobians[i];  // (k*D) x D row-major
      for (int a = 0; a < D; ++a)
        for (int row = 0; row < k; ++row)
          for (int b = 0; b < D; ++b) J[(a * k + row) * D + b] = (a == b) ? L_(row, i) : 0.0;
    }
  }
  return true;
}

}  // namespace vical

#pragma once
// Compares a cost function's analytic (or autodiff) Jacobians with central differences.
#include <ceres/cost_function.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <vector>

namespace vical::testing {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Numeric Jacobian of block b by central differences with step h (relative to |x| + 1).
inline RowMajor NumericJacobian(const ceres::CostFunction& cost, std::vector<std::vector<double>> params, size_t b,
                                double h = 1e-6) {
  const int R = cost.num_residuals();
  const int n = cost.parameter_block_sizes()[b];
  RowMajor J(R, n);
  std::vector<double> rp(R), rm(R);
  for (int i = 0; i < n; ++i) {
    const double x0 = params[b][i];
    const double step = h * (std::abs(x0) + 1.0);
    std::vector<const double*> ptr;
    params[b][i] = x0 + step;
    for (auto& p : params) ptr.push_back(p.data());
    EXPECT_TRUE(cost.Evaluate(ptr.data(), rp.data(), nullptr));
    params[b][i] = x0 - step;
    EXPECT_TRUE(cost.Evaluate(ptr.data(), rm.data(), nullptr));
    params[b][i] = x0;
    for (int r = 0; r < R; ++r) J(r, i) = (rp[r] - rm[r]) / (2 * step);
  }
  return J;
}

inline std::vector<RowMajor> AnalyticJacobians(const ceres::CostFunction& cost,
                                               const std::vector<std::vector<double>>& params,
                                               std::vector<double>* residuals = nullptr) {
  const int R = cost.num_residuals();
  std::vector<RowMajor> J;
  std::vector<double*> jptr;
  for (size_t b = 0; b < params.size(); ++b) J.emplace_back(R, cost.parameter_block_sizes()[b]);
  for (auto& j : J) jptr.push_back(j.data());
  std::vector<const double*> ptr;
  for (auto& p : params) ptr.push_back(p.data());
  std::vector<double> r(R);
  EXPECT_TRUE(cost.Evaluate(ptr.data(), r.data(), jptr.data()));
  if (residuals) *residuals = r;
  return J;
}

// Expects every block's Jacobian to match central differences within
// tol * (1 + max |J_numeric|) per block.
inline void ExpectJacobiansMatchNumeric(const ceres::CostFunction& cost, const std::vector<std::vector<double>>& params,
                                        double tol = 1e-6, double h = 1e-6) {
  ASSERT_EQ(params.size(), cost.parameter_block_sizes().size());
  const auto J = AnalyticJacobians(cost, params);
  for (size_t b = 0; b < params.size(); ++b) {
    const RowMajor Jn = NumericJacobian(cost, params, b, h);
    const double scale = 1.0 + Jn.cwiseAbs().maxCoeff();
    EXPECT_LE((J[b] - Jn).cwiseAbs().maxCoeff(), tol * scale)
        << "block " << b << "\nanalytic:\n" << J[b] << "\nnumeric:\n" << Jn;
  }
}

}  // namespace vical::testing

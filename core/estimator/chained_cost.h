#pragma once
// ChainedCost: r(x) = second(first(x_a), x_b) as one ceres::CostFunction, with the chain rule
// J_r/x_a = J_second/y * J_first/x_a done in double precision.
//
// Why: a measurement model that is "expensive kinematics, then a cheap sensor model with many
// parameters" (the IMU intrinsics: Exp, right Jacobian and their derivatives of the pose spline
// state, then a few 3x3 products with scales, misalignments, g-sensitivity and lever arms) would,
// as one autodiff functor, carry jets as wide as ALL its parameters through the expensive part.
// Split in two, the kinematics carry jets of the pose state and gravity only, and the sensor model
// carries jets of the kinematic quantities and its own parameters. The result is the same function
// with the same Jacobian (checked against numeric differentiation in functors_test.cc).
//
// Block layout: `first` has parameter blocks first_blocks[j] of the chained cost; `second`'s block 0
// is first's output y and its block j >= 1 is block second_blocks[j - 1] of the chained cost. Every
// chained block belongs to exactly one of the two.
#include <ceres/cost_function.h>

#include <memory>
#include <vector>

namespace vical {

class ChainedCost final : public ceres::CostFunction {
 public:
  ChainedCost(std::unique_ptr<ceres::CostFunction> first, std::vector<int> first_blocks,
              std::unique_ptr<ceres::CostFunction> second, std::vector<int> second_blocks);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  std::unique_ptr<ceres::CostFunction> first_, second_;
  std::vector<int> first_blocks_, second_blocks_;
};

}  // namespace vical

#include "core/estimator/chained_cost.h"

#include <Eigen/Core>

#include "core/util/error.h"

namespace vical {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

ChainedCost::ChainedCost(std::unique_ptr<ceres::CostFunction> first, std::vector<int> first_blocks,
                         std::unique_ptr<ceres::CostFunction> second, std::vector<int> second_blocks)
    : first_(std::move(first)),
      second_(std::move(second)),
      first_blocks_(std::move(first_blocks)),
      second_blocks_(std::move(second_blocks)) {
  const auto& s1 = first_->parameter_block_sizes();
  const auto& s2 = second_->parameter_block_sizes();
  VICAL_CHECK(s1.size() == first_blocks_.size() && s2.size() == second_blocks_.size() + 1);
  VICAL_CHECK(s2[0] == first_->num_residuals());
  const size_t n = first_blocks_.size() + second_blocks_.size();
  std::vector<int> sizes(n, -1);
  for (size_t j = 0; j < s1.size(); ++j) {
    VICAL_CHECK(first_blocks_[j] >= 0 && static_cast<size_t>(first_blocks_[j]) < n && sizes[first_blocks_[j]] < 0);
    sizes[first_blocks_[j]] = s1[j];
  }
  for (size_t j = 0; j < second_blocks_.size(); ++j) {
    VICAL_CHECK(second_blocks_[j] >= 0 && static_cast<size_t>(second_blocks_[j]) < n && sizes[second_blocks_[j]] < 0);
    sizes[second_blocks_[j]] = s2[j + 1];
  }
  *mutable_parameter_block_sizes() = sizes;
  set_num_residuals(second_->num_residuals());
}

bool ChainedCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const int ny = first_->num_residuals();
  const int R = num_residuals();
  const auto& s1 = first_->parameter_block_sizes();
  const size_t n1 = s1.size(), n2 = second_blocks_.size();
  // Small fixed upper bounds keep this allocation-free; the IMU models need far less.
  constexpr int kMaxY = 16, kMaxBlocks = 8, kMaxFirstJacobian = 16 * 32;
  VICAL_CHECK(ny <= kMaxY && n1 <= kMaxBlocks && n2 + 1 <= kMaxBlocks);
  const double* p1[kMaxBlocks];
  for (size_t j = 0; j < n1; ++j) p1[j] = parameters[first_blocks_[j]];
  double y[kMaxY];
  bool need_first_jacobian = false;
  if (jacobians)
    for (size_t j = 0; j < n1; ++j) need_first_jacobian |= jacobians[first_blocks_[j]] != nullptr;
  double J1_storage[kMaxBlocks][kMaxFirstJacobian];
  double* J1[kMaxBlocks];
  for (size_t j = 0; j < n1; ++j) {
    VICAL_CHECK(ny * s1[j] <= kMaxFirstJacobian);
    J1[j] = need_first_jacobian && jacobians[first_blocks_[j]] ? J1_storage[j] : nullptr;
  }
  if (!first_->Evaluate(p1, y, need_first_jacobian ? J1 : nullptr)) return false;

  const double* p2[kMaxBlocks];
  p2[0] = y;
  for (size_t j = 0; j < n2; ++j) p2[j + 1] = parameters[second_blocks_[j]];
  double J_y[16 * kMaxY];
  VICAL_CHECK(R * ny <= 16 * kMaxY);
  double* J2[kMaxBlocks];
  J2[0] = need_first_jacobian ? J_y : nullptr;
  for (size_t j = 0; j < n2; ++j) J2[j + 1] = jacobians ? jacobians[second_blocks_[j]] : nullptr;
  if (!second_->Evaluate(p2, residuals, jacobians ? J2 : nullptr)) return false;

  if (!need_first_jacobian) return true;
  const Eigen::Map<const RowMajorMatrix> Jy(J_y, R, ny);
  for (size_t j = 0; j < n1; ++j) {
    double* out = jacobians[first_blocks_[j]];
    if (!out) continue;
    Eigen::Map<RowMajorMatrix> J(out, R, s1[j]);
    J.noalias() = Jy * Eigen::Map<const RowMajorMatrix>(J1[j], ny, s1[j]);
  }
  return true;
}

}  // namespace vical

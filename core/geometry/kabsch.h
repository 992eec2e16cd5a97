#pragma once
// The rotation that best maps one set of vectors onto another.
#include <Eigen/Core>
#include <Eigen/SVD>
#include <vector>

namespace vical {

// Closed-form R minimising sum_k |R a_k - b_k|^2 (Kabsch; a proper rotation).
inline Eigen::Matrix3d Kabsch(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < a.size(); ++k) H += b[k] * a[k].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() > 0 ? 1.0 : -1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace vical

#include "core/estimator/functors/target_view_corner_error.h"

#include <ceres/jet.h>

#include <Eigen/Geometry>

#include "core/util/error.h"

namespace vical {

TargetViewCornerError::TargetViewCornerError(CameraModelPtr camera, bool relative, std::vector<Eigen::Vector3d> p_target,
                                             std::vector<Eigen::Vector2d> uv, double sigma_px)
    : camera_(std::move(camera)), relative_(relative), p_target_(std::move(p_target)), uv_(std::move(uv)),
      inv_sigma_(1.0 / sigma_px), n_f_(static_cast<int>(camera_->intrinsics().size())),
      n_k_(static_cast<int>(camera_->distortion().size())) {
  VICAL_CHECK(p_target_.size() == uv_.size() && !p_target_.empty());
  VICAL_CHECK_MSG(n_f_ + n_k_ <= kMaxParams, "camera model '" << camera_->name() << "' has more than " << kMaxParams
                                                              << " intrinsics and distortion coefficients");
  auto& sizes = *mutable_parameter_block_sizes();
  sizes = {4, 3};
  if (relative_) sizes.insert(sizes.end(), {4, 3});
  sizes.push_back(n_f_);
  if (n_k_ > 0) sizes.push_back(n_k_);
  set_num_residuals(2 * static_cast<int>(p_target_.size()));
}

bool TargetViewCornerError::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  using Jet = ceres::Jet<double, 8>;  // d / d (q_c0_target, q_cn_c0)
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  auto rotation = [](const double* q, int slot) {
    const Eigen::Quaternion<Jet> qj(Jet(q[3], slot + 3), Jet(q[0], slot), Jet(q[1], slot + 1), Jet(q[2], slot + 2));
    return Eigen::Matrix<Jet, 3, 3>(qj.normalized().toRotationMatrix());
  };
  const Eigen::Matrix<Jet, 3, 3> R_v = rotation(parameters[0], 0);
  const Eigen::Matrix<Jet, 3, 1> t_v = Eigen::Map<const Eigen::Vector3d>(parameters[1]).cast<Jet>();
  Eigen::Matrix<Jet, 3, 3> R_n = Eigen::Matrix<Jet, 3, 3>::Identity();
  Eigen::Matrix<Jet, 3, 1> t_n = Eigen::Matrix<Jet, 3, 1>::Zero();
  if (relative_) {
    R_n = rotation(parameters[2], 4);
    t_n = Eigen::Map<const Eigen::Vector3d>(parameters[3]).cast<Jet>();
  }
  const int b_f = relative_ ? 4 : 2;  // index of the intrinsics block
  const double* f = parameters[b_f];
  const double* k = n_k_ > 0 ? parameters[b_f + 1] : nullptr;
  const bool want = jacobians != nullptr;
  const bool want_params = want && (jacobians[b_f] || (n_k_ > 0 && jacobians[b_f + 1]));
  Eigen::Matrix3d R_n_value;  // d p_cam / d t_c0_target
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R_n_value(r, c) = R_n(r, c).a;
  const int n_params = n_f_ + n_k_;
  double J_params[2 * kMaxParams];
  const int rows = num_residuals();
  for (size_t m = 0; m < p_target_.size(); ++m) {
    const Eigen::Matrix<Jet, 3, 1> p_cam = R_n * (R_v * p_target_[m].cast<Jet>() + t_v) + t_n;
    const Eigen::Vector3d pc(p_cam.x().a, p_cam.y().a, p_cam.z().a);
    Eigen::Vector2d proj;
    Eigen::Matrix<double, 2, 3> J_p;
    if (!camera_->ProjectWithParameters(pc, f, k, &proj, want ? &J_p : nullptr, want_params ? J_params : nullptr))
      return false;  // behind the camera or outside the model's domain
    const int row = 2 * static_cast<int>(m);
    residuals[row] = (proj.x() - uv_[m].x()) * inv_sigma_;
    residuals[row + 1] = (proj.y() - uv_[m].y()) * inv_sigma_;
    if (!want) continue;
    Eigen::Matrix<double, 3, 8> dp;  // d p_cam / d (q_c0_target, q_cn_c0)
    for (int r = 0; r < 3; ++r) dp.row(r) = p_cam[r].v.transpose();
    const Eigen::Matrix<double, 2, 3> Jw = inv_sigma_ * J_p;
    const Eigen::Matrix<double, 2, 8> Jq = Jw * dp;
    if (jacobians[0]) Eigen::Map<RowMajor>(jacobians[0], rows, 4).middleRows(row, 2) = Jq.leftCols<4>();
    if (jacobians[1]) Eigen::Map<RowMajor>(jacobians[1], rows, 3).middleRows(row, 2) = Jw * R_n_value;
    if (relative_) {
      if (jacobians[2]) Eigen::Map<RowMajor>(jacobians[2], rows, 4).middleRows(row, 2) = Jq.rightCols<4>();
      if (jacobians[3]) Eigen::Map<RowMajor>(jacobians[3], rows, 3).middleRows(row, 2) = Jw;
    }
    for (int b = 0; b < (n_k_ > 0 ? 2 : 1); ++b) {
      double* out = jacobians[b_f + b];
      if (!out) continue;
      const int cols = b == 0 ? n_f_ : n_k_, first = b == 0 ? 0 : n_f_;
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < cols; ++c) out[(row + r) * cols + c] = inv_sigma_ * J_params[r * n_params + first + c];
    }
  }
  return true;
}

}  // namespace vical

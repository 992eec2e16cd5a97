#include "core/estimator/functors/camera_effects_corner_error.h"

#include <ceres/jet.h>

#include <Eigen/Geometry>
#include <algorithm>

#include "core/geometry/so3.h"
#include "core/util/error.h"

namespace vical {

CameraEffectsCornerError::CameraEffectsCornerError(CameraModelPtr camera, std::vector<Eigen::Vector3d> p_target,
                                                   std::vector<Eigen::Vector2d> uv, double sigma_px,
                                                   const Eigen::Matrix3d& R_ref)
    : camera_(std::move(camera)), p_target_(std::move(p_target)), uv_(std::move(uv)), inv_sigma_(1.0 / sigma_px),
      R_ref_(R_ref), half_height_(0.5 * camera_->height()),
      n_f_(static_cast<int>(camera_->intrinsics().size())), n_k_(static_cast<int>(camera_->distortion().size())) {
  auto& sizes = *mutable_parameter_block_sizes();
  sizes = {kStateSize, 4, 3, 1, 1, n_f_};
  if (n_k_ > 0) sizes.push_back(n_k_);
  set_num_residuals(2 * static_cast<int>(p_target_.size()));
  VICAL_CHECK_MSG(n_f_ + n_k_ <= kMaxParams, "camera model '" << camera_->name() << "' has more than " << kMaxParams
                                                              << " intrinsics and distortion coefficients");
}

bool CameraEffectsCornerError::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  using Jet = ceres::Jet<double, 10>;  // d / d (phi_m, p_m, q_cam_imu)
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const double* x = parameters[0];
  const Eigen::Map<const Vec6> x0(x), x1(x + 6), x2(x + 12), x3(x + 18);
  const double* q = parameters[1];
  const Eigen::Map<const Eigen::Vector3d> t_cam_imu(parameters[2]);
  const double s = parameters[3][0], line_delay = parameters[4][0];
  const double* f = parameters[5];
  const double* k = n_k_ > 0 ? parameters[6] : nullptr;
  const bool want = jacobians != nullptr;

  // R_cam_imu as jets over q (slots 6..9), once per image.
  const Eigen::Quaternion<Jet> qj(Jet(q[3], 9), Jet(q[0], 6), Jet(q[1], 7), Jet(q[2], 8));
  const Mat3<Jet> R_cam_imu = qj.normalized().toRotationMatrix();
  const Mat3<Jet> R_ref = R_ref_.cast<Jet>();
  // The pose at the frame time, shared by all corners with delta = 0 (line_delay at neutral).
  bool have_frame_pose = false;
  Mat3<Jet> R_imu_target_0;

  const int n_params = n_f_ + n_k_;
  double J_params[2 * kMaxParams];
  // The camera parameters' Jacobian only where asked for (Ceres skips constant blocks).
  const bool want_params = want && (jacobians[5] || (n_k_ > 0 && jacobians[6]));
  const int M = static_cast<int>(p_target_.size());
  for (int m = 0; m < M; ++m) {
    const double row = uv_[m].y() - half_height_;
    const double delta = line_delay * row;
    const Vec6 xm = x0 + delta * (x1 + (delta / 2) * (x2 + (delta / 3) * x3));
    Vec3<Jet> phi, p;
    for (int i = 0; i < 3; ++i) {
      phi[i] = Jet(xm[i], i);
      p[i] = Jet(xm[3 + i], 3 + i);
    }
    Mat3<Jet> R_imu_target;
    if (delta == 0 && have_frame_pose) {
      R_imu_target = R_imu_target_0;
    } else {
      R_imu_target = (R_ref * ExpSO3<Jet>(phi)).transpose();
      if (delta == 0) R_imu_target_0 = R_imu_target, have_frame_pose = true;
    }
    const Vec3<Jet> p_imu = R_imu_target * ((s * p_target_[m]).cast<Jet>() - p);
    const Vec3<Jet> p_cam = R_cam_imu * p_imu + t_cam_imu.cast<Jet>();
    const Eigen::Vector3d pc(p_cam.x().a, p_cam.y().a, p_cam.z().a);
    Eigen::Vector2d proj;
    Eigen::Matrix<double, 2, 3> J_p;
    if (!camera_->ProjectWithParameters(pc, f, k, &proj, want ? &J_p : nullptr, want_params ? J_params : nullptr))
      return false;  // behind the camera
    residuals[2 * m] = (proj.x() - uv_[m].x()) * inv_sigma_;
    residuals[2 * m + 1] = (proj.y() - uv_[m].y()) * inv_sigma_;
    if (!want) continue;

    // d p_cam / d (x_m, q), 3 x 10, and the residual's Jacobian with respect to them.
    Eigen::Matrix<double, 3, 10> dp;
    for (int r = 0; r < 3; ++r) dp.row(r) = p_cam[r].v.transpose();
    const Eigen::Matrix<double, 2, 10> J = inv_sigma_ * J_p * dp;
    const Eigen::Matrix<double, 2, 6> J_x = J.leftCols<6>();
    if (jacobians[0]) {
      Eigen::Map<RowMajor> out(jacobians[0], num_residuals(), kStateSize);
      double c = 1;  // delta^j / j!
      for (int j = 0; j < 4; ++j) {
        out.block(2 * m, 6 * j, 2, 6) = c * J_x;
        c *= delta / (j + 1);
      }
    }
    if (jacobians[1]) Eigen::Map<RowMajor>(jacobians[1], num_residuals(), 4).middleRows(2 * m, 2) = J.rightCols<4>();
    if (jacobians[2]) Eigen::Map<RowMajor>(jacobians[2], num_residuals(), 3).middleRows(2 * m, 2) = inv_sigma_ * J_p;
    if (jacobians[3]) {
      // d p_cam / d s = R_cam_imu R_imu_target p_target.
      Eigen::Matrix3d R_ci, R_it;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) R_ci(r, c) = R_cam_imu(r, c).a, R_it(r, c) = R_imu_target(r, c).a;
      Eigen::Map<Eigen::VectorXd>(jacobians[3], num_residuals()).segment<2>(2 * m) =
          inv_sigma_ * J_p * (R_ci * (R_it * p_target_[m]));
    }
    if (jacobians[4]) {
      const Vec6 dx_dld = row * (x1 + delta * (x2 + (delta / 2) * x3));
      Eigen::Map<Eigen::VectorXd>(jacobians[4], num_residuals()).segment<2>(2 * m) = J_x * dx_dld;
    }
    for (int b = 0; b < (n_k_ > 0 ? 2 : 1); ++b) {
      double* out = jacobians[5 + b];
      if (!out) continue;
      const int cols = b == 0 ? n_f_ : n_k_, first = b == 0 ? 0 : n_f_;
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < cols; ++c) out[(2 * m + r) * cols + c] = inv_sigma_ * J_params[r * n_params + first + c];
    }
  }
  return true;
}

}  // namespace vical

#pragma once
// Reprojection of the target corners that camera n sees in one view of a camera rig (no IMU, no
// spline: the camera calibration of `vical calibrate-cameras`):
//   e_m = (pi_k(T_cn_c0 * T_c0_target * p_target_m) - uv_m) / sigma_px
// with T_c0_target the pose of the reference camera c0 at this view, T_cn_c0 camera n's transform
// from it (absent for the reference camera itself: the identity) and k the camera's intrinsics and
// distortion coefficients, laid out as its camera model's.
//
// Blocks: q_c0_target (4, Eigen x,y,z,w), t_c0_target (3), then for n >= 1 q_cn_c0 (4) and
// t_cn_c0 (3), then the intrinsics and, where the model has any, the distortion coefficients;
// 2 residuals per corner. The quaternions enter through jets (8 wide), everything else through
// the camera model's own Jacobians; checked against numeric differentiation in the tests.
#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "core/sensors/camera_model.h"

namespace vical {

class TargetViewCornerError final : public ceres::CostFunction {
 public:
  static constexpr int kMaxParams = 16;  // intrinsics and distortion coefficients together

  // `relative`: camera n >= 1, with the q_cn_c0 and t_cn_c0 blocks.
  TargetViewCornerError(CameraModelPtr camera, bool relative, std::vector<Eigen::Vector3d> p_target,
                        std::vector<Eigen::Vector2d> uv, double sigma_px);

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  CameraModelPtr camera_;
  bool relative_;
  std::vector<Eigen::Vector3d> p_target_;
  std::vector<Eigen::Vector2d> uv_;
  double inv_sigma_;
  int n_f_, n_k_;
};

}  // namespace vical

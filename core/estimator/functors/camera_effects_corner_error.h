#pragma once
// Reprojection of the target corners of one image with the camera-side effects as parameters:
//   e_m = (pi_k(T_cam_imu * T_imu_target(t_m) * (s * p_target_m)) - uv_m) / sigma_px,
//   t_m = t_cam + d + line_delay * (v_m - height / 2)
// with
//   s           target_scale (effect "target-scale": the printed target is the YAML's scaled by s),
//   line_delay  the rolling shutter's row time (effect "rolling-shutter"; stamps at mid-frame),
//   k           the intrinsics and distortion coefficients (effect "camera-intrinsics").
// Neutral values s = 1, line_delay = 0, k = the camchain's give CornerReprojectionError exactly.
//
// The row time. The row v_m of a corner is where it is seen, so t_m solves t = t_cam + d +
// line_delay (v(t) - height/2). The functor uses the measured row v_m: it differs from v(t_m) by the
// corner's noise e, which moves t_m by line_delay e and the prediction by line_delay e dv/dt, i.e.
// the residual is e (1 - line_delay dv/dt): the noise is scaled by at most 1.5 % (60 us per row,
// 250 px/s image motion), with no bias. Iterating the projection would cost a second evaluation
// of every corner for that 1.5 %.
//
// The pose at t_m. The spline state is evaluated once per image, at t_cam + d, with its first three
// time derivatives; the pose of corner m is the third-order Taylor expansion in delta_m = t_m -
// (t_cam + d) of the spline's [phi, p]: x_m = x + delta x' + delta^2/2 x'' + delta^3/6 x''', then
// R_target_imu = R_ref Exp(phi_m) exactly. The truncation error is delta^4/24 x'''' at most: at
// 60 us per row over 240 rows (delta = 14 ms) and 500 rad/s^4, 1e-6 rad; within one spline segment
// the order-6 spline is a quintic, so only its 4th and 5th degree terms are dropped.
//
// Derivatives. The residual of corner m depends on the state only through x_m, so
// d e_m / d x^(j) = delta_m^j / j! d e_m / d x_m, and on line_delay through x_m and delta_m:
// d e_m / d line_delay = d e_m / d x_m (v_m - height/2) (x' + delta x'' + delta^2/2 x'''). So only
// d e_m / d (x_m, q_cam_imu) needs jets (10 wide); the translation, the scale and the camera
// parameters enter linearly or through the camera model's own Jacobians. This is the same function
// as a 41-wide autodiff of every block, at about a third of its cost (the extended model of model
// discovery evaluates it at every refit). Checked against numeric differentiation in the tests.
//
// Inner cost for SplineFactor: blocks pose state {0, 1, 2, 3} = [phi, p, phi', p', phi'', p'',
// phi''', p'''] (24, shifted by the time offset), q_cam_imu (4, Eigen x,y,z,w), t_cam_imu (3),
// target_scale (1), line_delay (1), intrinsics (as the camera model's), distortion (as the camera
// model's; no block when it has none); 2 residuals per corner.
#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "core/sensors/camera_model.h"

namespace vical {

class CameraEffectsCornerError final : public ceres::CostFunction {
 public:
  static constexpr int kStateSize = 24;  // derivatives 0..3 of [phi, p]
  static constexpr int kMaxParams = 16;  // intrinsics and distortion coefficients together

  CameraEffectsCornerError(CameraModelPtr camera, std::vector<Eigen::Vector3d> p_target,
                           std::vector<Eigen::Vector2d> uv, double sigma_px, const Eigen::Matrix3d& R_ref);
  static ceres::CostFunction* Create(CameraModelPtr camera, std::vector<Eigen::Vector3d> p_target,
                                     std::vector<Eigen::Vector2d> uv, double sigma_px, const Eigen::Matrix3d& R_ref) {
    return new CameraEffectsCornerError(std::move(camera), std::move(p_target), std::move(uv), sigma_px, R_ref);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  CameraModelPtr camera_;
  std::vector<Eigen::Vector3d> p_target_;
  std::vector<Eigen::Vector2d> uv_;
  double inv_sigma_;
  Eigen::Matrix3d R_ref_;
  double half_height_;
  int n_f_, n_k_;
};

}  // namespace vical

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
// (t_cam + d) of the spline's [phi, p]: x(t_m) = x + delta x' + delta^2/2 x'' + delta^3/6 x''',
// then R_target_imu = R_ref Exp(phi(t_m)) exactly. The truncation error is delta^4/24 x'''' at most:
// at 60 us per row over 240 rows (delta = 14 ms) and 500 rad/s^4, 1e-6 rad; within one spline
// segment the order-6 spline is a quintic, so only its 4th and 5th degree terms are dropped.
//
// Inner cost for SplineFactor: blocks pose state {0, 1, 2, 3} = [phi, p, phi', p', phi'', p'',
// phi''', p'''] (24, shifted by the time offset), q_cam_imu (4, Eigen x,y,z,w), t_cam_imu (3),
// target_scale (1), line_delay (1), intrinsics (kIntrinsics), distortion (kDistortion; no block
// when 0); 2 residuals per corner.
#include <ceres/autodiff_cost_function.h>
#include <ceres/jet.h>

#include <Eigen/Core>
#include <type_traits>
#include <vector>

#include "core/estimator/functors/corner_reprojection_error.h"
#include "core/geometry/so3.h"
#include "core/sensors/camera_model.h"

namespace vical {

// Projects with a CameraModel and given intrinsics `f` and distortion `k` (n_f and n_k values), for
// double or jet scalars (chain rule through its Jacobians with respect to the point and them).
template <typename T>
bool ProjectPointWithParameters(const CameraModel& camera, const Vec3<T>& p_cam, const T* f, int n_f, const T* k,
                                int n_k, T* uv) {
  if constexpr (std::is_same_v<T, double>) {
    Eigen::Vector2d out;
    if (!camera.ProjectWithParameters(p_cam, f, k, &out)) return false;
    uv[0] = out.x();
    uv[1] = out.y();
    return true;
  } else {
    constexpr int kMaxParams = 16;
    double fa[kMaxParams], ka[kMaxParams], J_params[2 * kMaxParams];
    for (int i = 0; i < n_f; ++i) fa[i] = f[i].a;
    for (int i = 0; i < n_k; ++i) ka[i] = k[i].a;
    const Eigen::Vector3d p(p_cam.x().a, p_cam.y().a, p_cam.z().a);
    Eigen::Vector2d out;
    Eigen::Matrix<double, 2, 3> J;
    if (!camera.ProjectWithParameters(p, fa, ka, &out, &J, J_params)) return false;
    const int n = n_f + n_k;
    for (int r = 0; r < 2; ++r) {
      uv[r].a = out[r];
      uv[r].v = J(r, 0) * p_cam.x().v + J(r, 1) * p_cam.y().v + J(r, 2) * p_cam.z().v;
      for (int i = 0; i < n_f; ++i) uv[r].v += J_params[r * n + i] * f[i].v;
      for (int i = 0; i < n_k; ++i) uv[r].v += J_params[r * n + n_f + i] * k[i].v;
    }
    return true;
  }
}

template <int kIntrinsics, int kDistortion>
struct CameraEffectsCornerError {
  static constexpr int kStateSize = 24;  // derivatives 0..3 of [phi, p]

  CameraEffectsCornerError(CameraModelPtr camera, std::vector<Eigen::Vector3d> p_target,
                           std::vector<Eigen::Vector2d> uv, double sigma_px, const Eigen::Matrix3d& R_ref)
      : camera(std::move(camera)), p_target(std::move(p_target)), uv(std::move(uv)), inv_sigma(1.0 / sigma_px),
        R_ref(R_ref), half_height(0.5 * this->camera->height()) {}

  template <typename T>
  bool Evaluate(const T* x, const T* q_cam_imu, const T* t_cam_imu, const T* target_scale, const T* line_delay,
                const T* f, const T* k, T* residual) const {
    using Vec6 = Eigen::Matrix<T, 6, 1>;
    const Eigen::Map<const Vec6> x0(x), x1(x + 6), x2(x + 12), x3(x + 18);
    const Eigen::Quaternion<T> q(q_cam_imu[3], q_cam_imu[0], q_cam_imu[1], q_cam_imu[2]);
    const Mat3<T> R_cam_imu = q.normalized().toRotationMatrix();
    const Eigen::Map<const Vec3<T>> t_ci(t_cam_imu);
    for (size_t m = 0; m < p_target.size(); ++m) {
      const T delta = line_delay[0] * T(uv[m].y() - half_height);
      const Vec6 xm = x0 + delta * (x1 + (delta / T(2)) * (x2 + (delta / T(3)) * x3));
      const Mat3<T> R_target_imu = R_ref.cast<T>() * ExpSO3<T>(Vec3<T>(xm.template head<3>()));
      const Vec3<T> p_imu = R_target_imu.transpose() * (target_scale[0] * p_target[m].cast<T>() - xm.template tail<3>());
      const Vec3<T> p_cam = R_cam_imu * p_imu + t_ci;
      T proj[2];
      if (!ProjectPointWithParameters<T>(*camera, p_cam, f, kIntrinsics, k, kDistortion, proj)) return false;
      residual[2 * m] = (proj[0] - T(uv[m].x())) * T(inv_sigma);
      residual[2 * m + 1] = (proj[1] - T(uv[m].y())) * T(inv_sigma);
    }
    return true;
  }

  // With distortion coefficients (kDistortion > 0) and without.
  template <typename T>
  bool operator()(const T* x, const T* q, const T* t, const T* s, const T* ld, const T* f, const T* k,
                  T* residual) const {
    return Evaluate(x, q, t, s, ld, f, k, residual);
  }
  template <typename T>
  bool operator()(const T* x, const T* q, const T* t, const T* s, const T* ld, const T* f, T* residual) const {
    return Evaluate<T>(x, q, t, s, ld, f, nullptr, residual);
  }

  static ceres::CostFunction* Create(CameraModelPtr camera, std::vector<Eigen::Vector3d> p_target,
                                     std::vector<Eigen::Vector2d> uv, double sigma_px, const Eigen::Matrix3d& R_ref) {
    const int n = static_cast<int>(p_target.size());
    auto* functor =
        new CameraEffectsCornerError(std::move(camera), std::move(p_target), std::move(uv), sigma_px, R_ref);
    if constexpr (kDistortion > 0)
      return new ceres::AutoDiffCostFunction<CameraEffectsCornerError, ceres::DYNAMIC, kStateSize, 4, 3, 1, 1,
                                             kIntrinsics, kDistortion>(functor, 2 * n);
    else
      return new ceres::AutoDiffCostFunction<CameraEffectsCornerError, ceres::DYNAMIC, kStateSize, 4, 3, 1, 1,
                                             kIntrinsics>(functor, 2 * n);
  }

  CameraModelPtr camera;
  std::vector<Eigen::Vector3d> p_target;
  std::vector<Eigen::Vector2d> uv;
  double inv_sigma;
  Eigen::Matrix3d R_ref;
  double half_height;
};

}  // namespace vical

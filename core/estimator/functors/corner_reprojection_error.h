#pragma once
// Reprojection of the target corners seen in one image (2013 paper, eq. 11a; 2017 paper, eq. 9):
//   e_m = (pi(T_cam_imu * T_imu_target(t_cam + d) * p_target_m) - uv_m) / sigma_px
// with T_target_imu(t) = (R_ref Exp(phi(t)), p(t)). One residual block per image keeps the pose
// evaluation shared by all its corners. The camera model is any CameraModel (projection and its
// 2x3 Jacobian); the pose chain is templated on the scalar.
// Inner cost for SplineFactor: blocks pose state {0} = [phi, p] (6, shifted by the time offset),
// q_cam_imu (4, Eigen x,y,z,w), t_cam_imu (3); 2 residuals per corner.
#include <ceres/autodiff_cost_function.h>
#include <ceres/jet.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <type_traits>
#include <vector>

#include "core/geometry/so3.h"
#include "core/sensors/camera_model.h"

namespace vical {

// T_cam_target from the spline state and the extrinsics.
template <typename T>
void CamFromTarget(const Eigen::Matrix3d& R_ref, const T* phi, const T* p, const T* q_cam_imu,
                   const T* t_cam_imu, Mat3<T>* R_cam_target, Vec3<T>* t_cam_target) {
  const Mat3<T> R_imu_target = (R_ref.cast<T>() * ExpSO3<T>(Eigen::Map<const Vec3<T>>(phi))).transpose();
  const Vec3<T> t_imu_target = -(R_imu_target * Eigen::Map<const Vec3<T>>(p));
  const Eigen::Quaternion<T> q(q_cam_imu[3], q_cam_imu[0], q_cam_imu[1], q_cam_imu[2]);
  const Mat3<T> R_cam_imu = q.normalized().toRotationMatrix();
  *R_cam_target = R_cam_imu * R_imu_target;
  *t_cam_target = R_cam_imu * t_imu_target + Eigen::Map<const Vec3<T>>(t_cam_imu);
}

// Projects with a CameraModel for double or jet scalars (chain rule through its 2x3 Jacobian).
template <typename T>
bool ProjectPoint(const CameraModel& camera, const Vec3<T>& p_cam, T* uv) {
  if constexpr (std::is_same_v<T, double>) {
    Eigen::Vector2d out;
    if (!camera.Project(p_cam, &out)) return false;
    uv[0] = out.x();
    uv[1] = out.y();
    return true;
  } else {
    const Eigen::Vector3d p(p_cam.x().a, p_cam.y().a, p_cam.z().a);
    Eigen::Vector2d out;
    Eigen::Matrix<double, 2, 3> J;
    if (!camera.Project(p, &out, &J)) return false;
    for (int r = 0; r < 2; ++r) {
      uv[r].a = out[r];
      uv[r].v = J(r, 0) * p_cam.x().v + J(r, 1) * p_cam.y().v + J(r, 2) * p_cam.z().v;
    }
    return true;
  }
}

struct CornerReprojectionError {
  CornerReprojectionError(CameraModelPtr camera, std::vector<Eigen::Vector3d> p_target,
                          std::vector<Eigen::Vector2d> uv, double sigma_px,
                          const Eigen::Matrix3d& R_ref)
      : camera(std::move(camera)), p_target(std::move(p_target)), uv(std::move(uv)),
        inv_sigma(1.0 / sigma_px), R_ref(R_ref) {}

  template <typename T>
  bool operator()(const T* pose, const T* q_cam_imu, const T* t_cam_imu, T* residual) const {
    Mat3<T> R;
    Vec3<T> t;
    CamFromTarget<T>(R_ref, pose, pose + 3, q_cam_imu, t_cam_imu, &R, &t);
    for (size_t m = 0; m < p_target.size(); ++m) {
      const Vec3<T> p_cam = R * p_target[m].cast<T>() + t;
      T proj[2];
      if (!ProjectPoint<T>(*camera, p_cam, proj)) return false;  // point behind the camera
      residual[2 * m] = (proj[0] - T(uv[m].x())) * T(inv_sigma);
      residual[2 * m + 1] = (proj[1] - T(uv[m].y())) * T(inv_sigma);
    }
    return true;
  }

  static ceres::CostFunction* Create(CameraModelPtr camera, std::vector<Eigen::Vector3d> p_target,
                                     std::vector<Eigen::Vector2d> uv, double sigma_px,
                                     const Eigen::Matrix3d& R_ref) {
    const int n = static_cast<int>(p_target.size());
    return new ceres::AutoDiffCostFunction<CornerReprojectionError, ceres::DYNAMIC, 6, 4, 3>(
        new CornerReprojectionError(std::move(camera), std::move(p_target), std::move(uv),
                                    sigma_px, R_ref),
        2 * n);
  }

  CameraModelPtr camera;
  std::vector<Eigen::Vector3d> p_target;
  std::vector<Eigen::Vector2d> uv;
  double inv_sigma;
  Eigen::Matrix3d R_ref;
};

}  // namespace vical

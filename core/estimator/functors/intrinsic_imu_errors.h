#pragma once
// Accelerometer and gyroscope measurements of the intrinsic and size-effect IMU models
// (core/estimator/imu_intrinsics.h). Inner costs for SplineFactor.
//
// Each measurement is evaluated in two stages joined by ChainedCost (core/estimator/chained_cost.h):
// the kinematics of the IMU frame (specific force f0, angular rate w and, for the accelerometer,
// angular acceleration w_dot) from the pose spline state and gravity, then the sensor model from
// those and the intrinsic parameters. The function is the one of imu_intrinsics.h either way; the
// split only keeps the autodiff jets of the trigonometric part narrow.
#include <ceres/autodiff_cost_function.h>

#include <memory>

#include "core/estimator/chained_cost.h"
#include "core/estimator/imu_intrinsics.h"

namespace vical {

// Stage 1. Pose state [phi, phi_dot, (phi_ddot,) p_ddot] and g_target -> [f0, w, (w_dot)].
template <bool kAngularAcceleration>
struct ImuFrameKinematicsStage {
  static constexpr int kPose = kAngularAcceleration ? 12 : 9;
  static constexpr int kOut = kAngularAcceleration ? 9 : 6;
  explicit ImuFrameKinematicsStage(const Eigen::Matrix3d& R_ref) : R_ref(R_ref) {}

  template <typename T>
  bool operator()(const T* pose, const T* gravity, T* out) const {
    using V = Eigen::Map<const Vec3<T>>;
    const Vec3<T> phi_ddot = kAngularAcceleration ? Vec3<T>(V(pose + 6)) : Vec3<T>(Vec3<T>::Zero());
    const auto k = ComputeImuFrameKinematics<T>(R_ref, V(pose), V(pose + 3), kAngularAcceleration ? &phi_ddot : nullptr,
                                                V(pose + kPose - 3), V(gravity));
    Eigen::Map<Vec3<T>> f0(out), omega(out + 3);
    f0 = k.f0;
    omega = k.omega;
    if (kAngularAcceleration) {
      Eigen::Map<Vec3<T>> omega_dot(out + 6);
      omega_dot = k.omega_dot;
    }
    return true;
  }

  static std::unique_ptr<ceres::CostFunction> Create(const Eigen::Matrix3d& R_ref) {
    return std::make_unique<ceres::AutoDiffCostFunction<ImuFrameKinematicsStage, kOut, kPose, 3>>(
        new ImuFrameKinematicsStage(R_ref));
  }

  Eigen::Matrix3d R_ref;
};

// Stage 2 of the accelerometer: [f0, w, w_dot], b_a, M_a (6), r_y, r_z -> whitened residual.
struct IntrinsicAccelerometerModelStage {
  IntrinsicAccelerometerModelStage(const Eigen::Vector3d& measured, double sigma)
      : measured(measured), inv_sigma(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* kin, const T* bias, const T* M_a, const T* r_y, const T* r_z, T* residual) const {
    using V = Eigen::Map<const Vec3<T>>;
    ImuFrameKinematics<T> k{V(kin), V(kin + 3), V(kin + 6)};
    Eigen::Map<Vec3<T>> r(residual);
    r = (PredictAccelerometer<T>(k, M_a, V(r_y), V(r_z), V(bias)) - measured.cast<T>()) * T(inv_sigma);
    return true;
  }

  Eigen::Vector3d measured;
  double inv_sigma;
};

// Stage 2 of the gyroscope: [f0, w], b_g, M_g (6), q_gyro_i (4), A (9, row-major) -> residual.
struct IntrinsicGyroscopeModelStage {
  IntrinsicGyroscopeModelStage(const Eigen::Vector3d& measured, double sigma)
      : measured(measured), inv_sigma(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* kin, const T* bias, const T* M_g, const T* q_gyro_i, const T* A, T* residual) const {
    using V = Eigen::Map<const Vec3<T>>;
    ImuFrameKinematics<T> k{V(kin), V(kin + 3), Vec3<T>(Vec3<T>::Zero())};
    Eigen::Map<Vec3<T>> r(residual);
    r = (PredictGyroscope<T>(k, M_g, q_gyro_i, A, V(bias)) - measured.cast<T>()) * T(inv_sigma);
    return true;
  }

  Eigen::Vector3d measured;
  double inv_sigma;
};

// Blocks: [phi, phi_dot, phi_ddot, p_ddot] (12, from the pose spline), b_a (3), g_target (3),
// M_a (6), r_y (3), r_z (3).
struct IntrinsicAccelerometerError {
  static ceres::CostFunction* Create(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref) {
    using Stage1 = ImuFrameKinematicsStage<true>;
    auto second = std::make_unique<ceres::AutoDiffCostFunction<IntrinsicAccelerometerModelStage, 3, 9, 3, 6, 3, 3>>(
        new IntrinsicAccelerometerModelStage(measured, sigma));
    return new ChainedCost(Stage1::Create(R_ref), {0, 2}, std::move(second), {1, 3, 4, 5});
  }
};

// Blocks: [phi, phi_dot, p_ddot] (9, from the pose spline), b_g (3), g_target (3), M_g (6),
// q_gyro_i (4), A (9, row-major).
struct IntrinsicGyroscopeError {
  static ceres::CostFunction* Create(const Eigen::Vector3d& measured, double sigma, const Eigen::Matrix3d& R_ref) {
    using Stage1 = ImuFrameKinematicsStage<false>;
    auto second = std::make_unique<ceres::AutoDiffCostFunction<IntrinsicGyroscopeModelStage, 3, 6, 3, 6, 4, 9>>(
        new IntrinsicGyroscopeModelStage(measured, sigma));
    return new ChainedCost(Stage1::Create(R_ref), {0, 2}, std::move(second), {1, 3, 4, 5});
  }
};

}  // namespace vical

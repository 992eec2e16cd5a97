#pragma once
// The IMU trajectory in the target frame, T_target_imu(t), as two uniform B-splines sharing their
// knot times (the papers' 6x1 pose spline, section II-D):
//   R_target_imu(t) = R_ref * Exp(phi(t)),   p_target_imu(t) = p(t),
// phi a rotation-vector spline and p a translation spline, both R^3-valued and linear in their
// knots. R_ref is a constant reference orientation (the orientation at the middle of the
// recording) so that phi stays small for a hand-held calibration motion, far from the 2*pi
// singularity of the rotation-vector parametrisation and with no unwrapping needed.
//
// Body-frame kinematics follow from core/geometry/so3.h:
//   omega_imu = J_r(phi) phi_dot, omega_dot_imu = d/dt omega_imu, a_target = p_ddot.
#include <Eigen/Core>

#include "core/geometry/pose.h"
#include "core/geometry/so3.h"
#include "core/spline/uniform_bspline.h"

namespace vical {

struct PoseSpline {
  UniformBSpline rotation;     // phi(t)
  UniformBSpline translation;  // p_target_imu(t)
  Eigen::Matrix3d R_ref = Eigen::Matrix3d::Identity();

  PoseSpline() = default;
  PoseSpline(int order, int64_t t_begin_ns, int64_t t_end_ns, int64_t dt_ns)
      : rotation(UniformBSpline::Covering(order, 3, t_begin_ns, t_end_ns, dt_ns)),
        translation(UniformBSpline::Covering(order, 3, t_begin_ns, t_end_ns, dt_ns)) {}

  bool Contains(double t_rel_s) const {
    int s;
    double u;
    return rotation.Locate(t_rel_s, &s, &u);
  }
  Pose T_target_imu(double t_rel_s) const {
    const Eigen::Vector3d phi = rotation.EvaluateRelative(t_rel_s, 0);
    return Pose(R_ref * ExpSO3<double>(phi), translation.EvaluateRelative(t_rel_s, 0));
  }
  Eigen::Vector3d omega_imu(double t_rel_s) const {
    return BodyAngularVelocity<double>(rotation.EvaluateRelative(t_rel_s, 0),
                                       rotation.EvaluateRelative(t_rel_s, 1));
  }
  Eigen::Vector3d omega_dot_imu(double t_rel_s) const {
    return BodyAngularAcceleration<double>(rotation.EvaluateRelative(t_rel_s, 0),
                                           rotation.EvaluateRelative(t_rel_s, 1),
                                           rotation.EvaluateRelative(t_rel_s, 2));
  }
  Eigen::Vector3d accel_target(double t_rel_s) const {
    return translation.EvaluateRelative(t_rel_s, 2);
  }
};

}  // namespace vical

#pragma once
// The IMU trajectory in the target frame, T_target_imu(t), as one uniform B-spline with 6-d knots
// [phi; p] (the papers' 6x1 pose spline, section II-D):
//   R_target_imu(t) = R_ref * Exp(phi(t)),   p_target_imu(t) = p(t),
// phi a rotation vector and p a translation, both linear in the knots. R_ref is a constant
// reference orientation (the orientation at the middle of the recording) so that phi stays small
// for a hand-held calibration motion, far from the 2*pi singularity of the rotation-vector
// parametrisation and with no unwrapping needed. One 6-d block per knot keeps the number of
// parameter blocks per factor low.
//
// A factor's pose state for derivatives {m0, m1, ...} is [phi^(m0); p^(m0); phi^(m1); p^(m1); ...]
// (6 values per derivative). Body-frame kinematics follow from core/geometry/so3.h:
//   omega_imu = J_r(phi) phi_dot, omega_dot_imu = d/dt omega_imu, a_target = p_ddot.
#include <Eigen/Core>
#include <vector>

#include "core/geometry/pose.h"
#include "core/geometry/so3.h"
#include "core/spline/uniform_bspline.h"

namespace vical {

// Knot components of the pose spline, for SplineTerm::components.
inline const std::vector<int> kPhiComponents = {0, 1, 2};
inline const std::vector<int> kPositionComponents = {3, 4, 5};

struct PoseSpline {
  UniformBSpline spline;  // knots [phi; p]
  Eigen::Matrix3d R_ref = Eigen::Matrix3d::Identity();

  PoseSpline() = default;
  PoseSpline(int order, int64_t t_begin_ns, int64_t t_end_ns, int64_t dt_ns)
      : spline(UniformBSpline::Covering(order, 6, t_begin_ns, t_end_ns, dt_ns)) {}

  double RelativeSeconds(int64_t t_ns) const { return spline.RelativeSeconds(t_ns); }
  Eigen::Vector3d phi(double t_rel_s, int derivative = 0) const {
    return spline.EvaluateRelative(t_rel_s, derivative).head<3>();
  }
  Eigen::Vector3d position(double t_rel_s, int derivative = 0) const {
    return spline.EvaluateRelative(t_rel_s, derivative).tail<3>();
  }
  Pose T_target_imu(double t_rel_s) const {
    const Eigen::VectorXd x = spline.EvaluateRelative(t_rel_s, 0);
    return Pose(R_ref * ExpSO3<double>(x.head<3>()), x.tail<3>());
  }
  Eigen::Vector3d omega_imu(double t_rel_s) const {
    return BodyAngularVelocity<double>(phi(t_rel_s, 0), phi(t_rel_s, 1));
  }
  Eigen::Vector3d omega_dot_imu(double t_rel_s) const {
    return BodyAngularAcceleration<double>(phi(t_rel_s, 0), phi(t_rel_s, 1), phi(t_rel_s, 2));
  }
  Eigen::Vector3d accel_target(double t_rel_s) const { return position(t_rel_s, 2); }
};

}  // namespace vical

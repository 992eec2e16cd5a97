#pragma once
// Rigid transforms. T_a_b maps points from frame b to frame a: p_a = T_a_b * p_b.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vical {

struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // R_a_b
  Eigen::Vector3d t = Eigen::Vector3d::Zero();      // a_t_a_b: origin of b expressed in a

  Pose() = default;
  Pose(const Eigen::Matrix3d& R_in, const Eigen::Vector3d& t_in) : R(R_in), t(t_in) {}

  static Pose FromMatrix(const Eigen::Matrix4d& T) {
    return Pose(T.topLeftCorner<3, 3>(), T.topRightCorner<3, 1>());
  }
  Eigen::Matrix4d Matrix() const {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = R;
    T.topRightCorner<3, 1>() = t;
    return T;
  }
  Pose Inverse() const { return Pose(R.transpose(), -R.transpose() * t); }
  Pose operator*(const Pose& other) const { return Pose(R * other.R, R * other.t + t); }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return R * p + t; }
};

}  // namespace vical

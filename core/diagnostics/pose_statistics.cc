#include "core/diagnostics/pose_statistics.h"

#include "core/diagnostics/statistics.h"
#include "core/geometry/so3.h"
#include "core/util/error.h"

namespace vical {

Pose MedianPose(const std::vector<Pose>& poses) {
  VICAL_CHECK(!poses.empty());
  const Eigen::Matrix3d R0 = poses.front().R;
  std::vector<double> c[6];
  for (const Pose& p : poses) {
    const Eigen::Vector3d r = LogSO3(p.R * R0.transpose());
    for (int i = 0; i < 3; ++i) c[i].push_back(r[i]), c[3 + i].push_back(p.t[i]);
  }
  Eigen::Vector3d r, t;
  for (int i = 0; i < 3; ++i) r[i] = Median(c[i]), t[i] = Median(c[3 + i]);
  return Pose(ExpSO3<double>(r) * R0, t);
}

Eigen::Matrix<double, 6, 6> ComposedCovariance(const Pose& T_a, const Pose& T_b, const Eigen::Matrix<double, 12, 12>& C) {
  const Pose T_out = T_a * T_b.Inverse();
  auto f = [&](const Eigen::Matrix<double, 12, 1>& d) {
    const Pose a(ExpSO3<double>(Eigen::Vector3d(d.segment<3>(0))) * T_a.R, T_a.t + d.segment<3>(3));
    const Pose b(ExpSO3<double>(Eigen::Vector3d(d.segment<3>(6))) * T_b.R, T_b.t + d.segment<3>(9));
    const Pose o = a * b.Inverse();
    Eigen::Matrix<double, 6, 1> y;
    y << LogSO3(o.R * T_out.R.transpose()), o.t - T_out.t;
    return y;
  };
  Eigen::Matrix<double, 6, 12> J;
  const double h = 1e-6;
  for (int i = 0; i < 12; ++i) {
    Eigen::Matrix<double, 12, 1> d = Eigen::Matrix<double, 12, 1>::Zero();
    d[i] = h;
    J.col(i) = (f(d) - f(-d)) / (2 * h);
  }
  return J * C * J.transpose();
}

}  // namespace vical

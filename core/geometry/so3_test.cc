#include "core/geometry/so3.h"

#include <gtest/gtest.h>

#include <random>

namespace vical {
namespace {

// Rotation vectors from tiny (series branch) to large angles.
std::vector<Eigen::Vector3d> TestVectors() {
  return {Eigen::Vector3d(1e-9, -2e-9, 0.5e-9), Eigen::Vector3d(0.01, -0.02, 0.03),
          Eigen::Vector3d(0.05, 0.06, -0.04),  // just around the series threshold
          Eigen::Vector3d(0.3, -0.5, 0.2), Eigen::Vector3d(1.5, 1.0, -2.0), Eigen::Vector3d(0.0, 0.0, 3.0)};
}

TEST(SO3, ExpMatchesAngleAxis) {
  for (const auto& phi : TestVectors()) {
    const Eigen::Matrix3d R = ExpSO3<double>(phi);
    const Eigen::Matrix3d ref = phi.norm() > 0 ? Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix()
                                               : Eigen::Matrix3d::Identity();
    EXPECT_LE((R - ref).norm(), 1e-14);
    EXPECT_LE((LogSO3(R) - phi).norm(), 1e-9 * (1 + phi.norm()));
  }
}

TEST(SO3, RightJacobianMatchesNumeric) {
  const double h = 1e-7;
  for (const auto& phi : TestVectors()) {
    const Eigen::Matrix3d Jr = RightJacobianSO3<double>(phi);
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d d = Eigen::Vector3d::Unit(i) * h;
      // Exp(phi + d) = Exp(phi) Exp(Jr d)  =>  Jr e_i = Log(Exp(phi)^T Exp(phi + d)) / h
      const Eigen::Vector3d col = LogSO3(ExpSO3<double>(phi).transpose() * ExpSO3<double>(phi + d)) / h;
      EXPECT_LE((Jr.col(i) - col).norm(), 1e-6) << phi.transpose();
    }
  }
}

TEST(SO3, BodyRatesMatchNumericDifferentiationOfACurve) {
  // phi(t) = a + b t + c t^2 / 2 + d t^3 / 6 around several points.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (const auto& a : TestVectors()) {
    const Eigen::Vector3d b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng)), d(u(rng), u(rng), u(rng));
    auto phi = [&](double t) -> Eigen::Vector3d { return a + b * t + c * t * t / 2 + d * t * t * t / 6; };
    auto phid = [&](double t) -> Eigen::Vector3d { return b + c * t + d * t * t / 2; };
    auto phidd = [&](double t) -> Eigen::Vector3d { return c + d * t; };
    const double t = 0.1, h = 1e-5;
    // Body angular velocity: Log(R(t)^T R(t+h)) / h, central form.
    const Eigen::Vector3d w_num =
        LogSO3(ExpSO3<double>(phi(t - h)).transpose() * ExpSO3<double>(phi(t + h))) / (2 * h);
    const Eigen::Vector3d w = BodyAngularVelocity<double>(phi(t), phid(t));
    EXPECT_LE((w - w_num).norm(), 1e-7) << a.transpose();
    const Eigen::Vector3d wd_num =
        (BodyAngularVelocity<double>(phi(t + h), phid(t + h)) - BodyAngularVelocity<double>(phi(t - h), phid(t - h))) /
        (2 * h);
    const Eigen::Vector3d wd = BodyAngularAcceleration<double>(phi(t), phid(t), phidd(t));
    EXPECT_LE((wd - wd_num).norm(), 1e-6) << a.transpose();
  }
}

}  // namespace
}  // namespace vical

#include "core/geometry/manifolds.h"

#include <ceres/manifold_test_utils.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace vical {
namespace {

// The invariant macros expect ceres' names (Vector, XPlusZeroIsXAt, ...) unqualified.
using namespace ceres;  // NOLINT

TEST(RotationManifold, InvariantsHold) {
  const RotationManifold m;
  for (const Eigen::Vector3d axis : {Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(-0.3, 0.1, 0.9)}) {
    for (double angle : {0.0, 0.4, 2.9}) {
      const Eigen::Quaterniond q(Eigen::AngleAxisd(angle, axis.normalized()));
      const Eigen::Vector4d x = q.coeffs();
      for (const Eigen::Vector3d d : {Eigen::Vector3d(0.1, -0.2, 0.05), Eigen::Vector3d(1e-3, 2e-3, -1e-3)}) {
        const Eigen::Quaterniond qy = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0, 1, 1).normalized())) * q;
        const Eigen::Vector4d y = qy.coeffs();
        EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(m, x, d, y, 1e-9);
      }
    }
  }
}

TEST(RotationManifold, TangentIsALeftPerturbationInRadians) {
  const RotationManifold m;
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 0, 1).normalized()));
  const Eigen::Vector3d d(0.01, -0.02, 0.03);
  Eigen::Quaterniond out;
  m.Plus(q.coeffs().data(), d.data(), out.coeffs().data());
  const Eigen::Matrix3d expected = Eigen::AngleAxisd(d.norm(), d.normalized()).toRotationMatrix() * q.toRotationMatrix();
  EXPECT_LE((out.toRotationMatrix() - expected).norm(), 1e-12);
}

TEST(FixedNormManifold, InvariantsHoldAndNormIsKept) {
  const auto manifold = MakeFixedNormManifold();
  const ceres::Manifold& m = *manifold;
  const Eigen::Vector3d x(0.1, -9.7, 1.2);
  const Eigen::Vector3d y = Eigen::Vector3d(1.0, -9.0, -3.0).normalized() * x.norm();
  const Eigen::Vector2d d(0.02, -0.01);
  EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(m, x, d, y, 1e-9);
  Eigen::Vector3d out;
  m.Plus(x.data(), d.data(), out.data());
  EXPECT_NEAR(out.norm(), x.norm(), 1e-12);
}

}  // namespace
}  // namespace vical

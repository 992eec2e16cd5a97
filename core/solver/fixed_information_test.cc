// The noise-level redundancies of ResidualRedundancy (fixed_information.h) on a linear problem whose
// traces tr(H^-1 H_k) are known exactly: three parameters seen by two kinds of scalar factors, a
// weak, numerous kind ("many": 400 rows) and a strong, scarce one ("few": 6 rows, 30 times the
// weight) that fixes most of the estimate, so that the few absorb nearly all of the 3 parameters.
// The estimate must be within 4 of its standard errors of the exact trace, and the standard error
// within the bound of probes in each kind's residual space, sqrt(2 tr / probes).
#include <gtest/gtest.h>

#include <ceres/sized_cost_function.h>

#include <Eigen/LU>

#include <cmath>
#include <random>

#include "core/solver/fixed_information.h"
#include "core/solver/solver.h"

namespace vical {
namespace {

// r = j . x - y.
class LinearResidual final : public ceres::SizedCostFunction<1, 3> {
 public:
  LinearResidual(const Eigen::Vector3d& j, double y) : j_(j), y_(y) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = j_.dot(Eigen::Map<const Eigen::Vector3d>(p[0])) - y_;
    if (J && J[0])
      for (int i = 0; i < 3; ++i) J[0][i] = j_[i];
    return true;
  }

 private:
  Eigen::Vector3d j_;
  double y_;
};

TEST(ResidualRedundancy, TracesOfAWeakAndAStrongKindWithinTheirStandardErrors) {
  EstimatorGraph graph;
  const double start[3] = {0, 0, 0};
  double* x = graph.AddCalibrationVariable("x", "x", 3, ManifoldKind::kEuclidean, "1", start);
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  Eigen::Matrix3d H_many = Eigen::Matrix3d::Zero(), H_few = Eigen::Matrix3d::Zero();
  auto add = [&](const char* kind, double weight, Eigen::Matrix3d* H) {
    // The parameters in units of very different size (as a spline's knots, a photometric gain and an
    // exposure time in seconds are): the traces do not depend on them, probes in the parameter space do.
    const Eigen::Vector3d j = weight * Eigen::Vector3d(n01(rng), 100 * n01(rng), 0.01 * n01(rng));
    *H += j * j.transpose();
    Factor f;
    f.kind = kind;
    f.measurement_dim = 1;
    f.num_measurements = 1;
    f.cost = std::make_shared<LinearResidual>(j, weight * n01(rng));
    f.blocks = {x};
    graph.AddFactor(std::move(f));
  };
  for (int i = 0; i < 400; ++i) add("many", 1.0, &H_many);
  for (int i = 0; i < 6; ++i) add("few", 30.0, &H_few);
  const CovarianceResult cov = ComputeCovariance(graph, /*keep_factor=*/true);
  ASSERT_TRUE(cov.ok && cov.factor) << cov.message;
  const Eigen::Matrix3d H = H_many + H_few, H_inv = H.inverse();
  const std::map<std::string, double> exact = {{"many", (H_inv * H_many).trace()}, {"few", (H_inv * H_few).trace()}};
  for (const int probes : {6, 24}) {
    const auto red = ResidualRedundancy(graph, *cov.factor, probes, 1);
    for (const auto& [kind, trace] : exact) {
      SCOPED_TRACE(kind + ", " + std::to_string(probes) + " probes");
      const KindRedundancy& r = red.at(kind);
      EXPECT_EQ(r.components, kind == "many" ? 400 : 6);
      EXPECT_LE(std::abs(r.absorbed - trace), 4 * r.absorbed_se + 1e-12) << r.absorbed << " for " << trace;
      // The standard error's bound, with room for its own estimate from `probes` samples (its
      // relative scatter is about 1 / sqrt(2 (probes - 1)): 2.5 of it).
      EXPECT_LE(r.absorbed_se, std::sqrt(2 * trace / probes) * (1 + 2.5 / std::sqrt(2.0 * (probes - 1))));
    }
  }
}

}  // namespace
}  // namespace vical

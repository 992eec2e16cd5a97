// vical's Levenberg-Marquardt where Gauss-Newton overshoots: a one-parameter problem whose full
// step raises the cost, or lands where the factor cannot be evaluated (as a time offset outside its
// padding), must be rejected and damped until a step succeeds, and end at the optimum with the
// covariance of its last, undamped factorisation.
#include <gtest/gtest.h>

#include <ceres/sized_cost_function.h>

#include <cmath>

#include "core/solver/solver.h"

namespace vical {
namespace {

// r(x) = 10 atan(x - 3): Gauss-Newton from 0 jumps to 12.5 (r rises from -12.5 to 14.7); the
// factor refuses x > limit. At the optimum x = 3, dr/dx = 10, so H = 100 and the variance 0.01.
class AtanResidual final : public ceres::SizedCostFunction<1, 1> {
 public:
  explicit AtanResidual(double limit) : limit_(limit) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    const double x = p[0][0];
    if (x > limit_) return false;
    r[0] = 10 * std::atan(x - 3);
    if (J && J[0]) J[0][0] = 10 / (1 + (x - 3) * (x - 3));
    return true;
  }

 private:
  double limit_;
};

struct OneParameter {
  EstimatorGraph graph;
  double* x = nullptr;
  explicit OneParameter(double limit) {
    x = graph.Allocate(1, 0.0);
    Variable v;
    v.name = v.group = "x";
    v.data = x;
    v.size = 1;
    v.calibration = true;
    v.unit = "m";
    graph.AddVariable(v);
    Factor f;
    f.kind = "atan";
    f.cost = std::make_shared<AtanResidual>(limit);
    f.blocks = {x};
    graph.AddFactor(std::move(f));
  }
};

TEST(LevenbergMarquardt, RejectsOvershootingStepsAndEndsAtTheOptimumWithItsCovariance) {
  for (const double limit : {1e9, 8.0}) {  // the overshoot raises the cost; it cannot be evaluated
    SCOPED_TRACE("factor refuses x > " + std::to_string(limit));
    OneParameter p(limit);
    std::vector<IterationEvent> events;
    CovarianceResult cov;
    SolverOptions o;
    o.function_tolerance = 1e-12;
    const SolverSummary s = Solve(&p.graph, o, nullptr, [&](const IterationEvent& e) { events.push_back(e); }, &cov);
    ASSERT_TRUE(s.converged) << s.message;
    EXPECT_NEAR(*p.x, 3.0, 1e-6);
    // The first step was rejected: its event reports the unchanged cost.
    ASSERT_GE(events.size(), 3u);
    EXPECT_EQ(events[1].cost, events[0].cost);
    for (size_t k = 1; k < events.size(); ++k) EXPECT_LE(events[k].cost, events[k - 1].cost);
    ASSERT_TRUE(cov.ok) << cov.message;
    EXPECT_NEAR(cov.blocks.at("x")(0, 0), 0.01, 1e-8);
  }
}

}  // namespace
}  // namespace vical

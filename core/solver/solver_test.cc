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
    const double start = 0.0;
    x = graph.AddCalibrationVariable("x", "x", 1, ManifoldKind::kEuclidean, "m", &start);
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

// r_1 = 10 (x - 1) and r_2 = w^2 + b. With b = 1 the cost falls as W = w^2 falls, so w's optimum
// is 0, at the edge of what W = w^2 can be (a kernel weight the images would have negative). From
// w = 1e-3, J^T J for w is 4e-6 and Gauss-Newton's step for it -500: the true cost rises with the
// step's square, and no damping short of a step w cannot see (lambda ~ 1e6) lowers it, while the
// decrease such a step predicts is below the tolerance. With b = -1 the optimum w = 1 is inside,
// and from near 0 Gauss-Newton overshoots the other way. Marked squared, the solver adds the size
// of the curvature the square contributes, |2 dC/dW| = |2 (w^2 + b)| (normal_equations.h).
struct SquaredParameter {
  EstimatorGraph graph;
  double *x = nullptr, *w = nullptr;
  SquaredParameter(bool squared, double b) {
    const double x0 = 0.0, w0 = 1e-3;
    x = graph.AddCalibrationVariable("x", "x", 1, ManifoldKind::kEuclidean, "1", &x0);
    w = graph.AddCalibrationVariable("w", "w", 1, ManifoldKind::kEuclidean, "1", &w0);
    graph.mutable_variables().back().squared = squared;
    Factor f;
    f.kind = "both";
    f.cost = std::make_shared<TwoResiduals>(b);
    f.blocks = {x, w};
    graph.AddFactor(std::move(f));
  }
  class TwoResiduals final : public ceres::SizedCostFunction<2, 1, 1> {
   public:
    explicit TwoResiduals(double b) : b_(b) {}
    bool Evaluate(double const* const* p, double* r, double** J) const override {
      const double x = p[0][0], w = p[1][0];
      r[0] = 10 * (x - 1);
      r[1] = w * w + b_;
      if (J && J[0]) J[0][0] = 10, J[0][1] = 0;
      if (J && J[1]) J[1][0] = 0, J[1][1] = 2 * w;
      return true;
    }

   private:
    double b_;
  };
};

TEST(LevenbergMarquardt, ASquaredParameterNearZeroGetsTheCurvatureOfItsSquare) {
  SolverOptions o;
  o.function_tolerance = 1e-6;  // the direct error's (controller.cc)
  {
    SquaredParameter p(false, 1.0);
    const SolverSummary s = Solve(&p.graph, o, nullptr);
    EXPECT_FALSE(s.converged && std::abs(*p.w) < 1e-4) << "J^T J alone converged: the test shows nothing";
  }
  {
    SCOPED_TRACE("optimum at the edge, w = 0");
    SquaredParameter p(true, 1.0);
    const SolverSummary s = Solve(&p.graph, o, nullptr);
    ASSERT_TRUE(s.converged) << s.message;
    EXPECT_LE(s.iterations, 5);  // Newton's steps take w to about 2 w^3
    EXPECT_NEAR(*p.x, 1.0, 1e-6);
    EXPECT_LT(std::abs(*p.w), 1e-4);
  }
  {
    SCOPED_TRACE("optimum inside, w = 1");
    SquaredParameter p(true, -1.0);
    const SolverSummary s = Solve(&p.graph, o, nullptr);
    ASSERT_TRUE(s.converged) << s.message;
    EXPECT_LE(s.iterations, 20);  // w at most doubles per step from 1e-3 (10 steps), then Gauss-Newton
    EXPECT_NEAR(*p.x, 1.0, 1e-6);
    EXPECT_NEAR(std::abs(*p.w), 1.0, 1e-3);
  }
}

}  // namespace
}  // namespace vical

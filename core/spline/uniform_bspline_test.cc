#include "core/spline/uniform_bspline.h"

#include <gtest/gtest.h>

#include <random>

namespace vical {
namespace {

UniformBSpline RandomSpline(int order, int dim, unsigned seed) {
  UniformBSpline s(order, dim, 1'000'000'000, 10'000'000, 20);  // 100 Hz knots, t0 = 1 s
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (double& c : s.knot_storage()) c = u(rng);
  return s;
}

class SplineOrderTest : public ::testing::TestWithParam<int> {};

TEST_P(SplineOrderTest, WeightsSumToOneAndDerivativeWeightsToZero) {
  const UniformBSpline s = RandomSpline(GetParam(), 3, 1);
  double w[UniformBSpline::kMaxOrder];
  for (double u : {0.0, 0.13, 0.5, 0.99}) {
    s.Weights(u, 0, w);
    double sum = 0;
    for (int j = 0; j < s.order(); ++j) {
      sum += w[j];
      EXPECT_GE(w[j], -1e-15);  // B-spline basis functions are non-negative
    }
    EXPECT_NEAR(sum, 1.0, 1e-14);
    for (int m = 1; m < 4; ++m) {
      s.Weights(u, m, w);
      double dsum = 0;
      for (int j = 0; j < s.order(); ++j) dsum += w[j];
      EXPECT_NEAR(dsum, 0.0, 1e-6 * std::pow(s.dt_s(), -m));
    }
  }
}

TEST_P(SplineOrderTest, DerivativesMatchNumericDifferentiation) {
  const UniformBSpline s = RandomSpline(GetParam(), 3, 2);
  const double h = 1e-6;
  const int max_m = std::min(3, s.order() - 1);
  for (double t : {0.0123, 0.0537, 0.0999, 0.1234}) {  // not on knots: the k-1'th derivative jumps there
    for (int m = 1; m <= max_m; ++m) {
      const Eigen::VectorXd analytic = s.EvaluateRelative(t, m);
      const Eigen::VectorXd numeric =
          (s.EvaluateRelative(t + h, m - 1) - s.EvaluateRelative(t - h, m - 1)) / (2 * h);
      EXPECT_LE((analytic - numeric).norm(), 1e-5 * (1 + analytic.norm())) << "order " << s.order() << " m " << m;
    }
  }
}

TEST_P(SplineOrderTest, ContinuousAcrossKnots) {
  const UniformBSpline s = RandomSpline(GetParam(), 2, 3);
  // C^(k-2): value and derivatives up to k-2 agree on both sides of a knot.
  const double t_knot = 5 * s.dt_s(), eps = 1e-9;
  for (int m = 0; m <= s.order() - 2 && m <= 3; ++m) {
    const Eigen::VectorXd a = s.EvaluateRelative(t_knot - eps, m), b = s.EvaluateRelative(t_knot + eps, m);
    EXPECT_LE((a - b).norm(), 1e-5 * std::pow(s.dt_s(), -m) * (m + 1)) << "derivative " << m;
  }
}

TEST_P(SplineOrderTest, ReproducesPolynomialsOfLowerDegree) {
  // A uniform B-spline of order k reproduces polynomials of degree < k; the fit finds them.
  UniformBSpline s(GetParam(), 1, 0, 50'000'000, 40);
  std::vector<int64_t> t;
  Eigen::MatrixXd y(1, 400);
  auto poly = [&](double x) { return 0.3 - 1.2 * x + 0.7 * x * x; };
  for (int i = 0; i < 400; ++i) {
    t.push_back(static_cast<int64_t>(i) * 4'000'000);
    y(0, i) = poly(i * 0.004);
  }
  FitSpline(t, y, 1e-12, &s);
  for (double x : {0.1, 0.7, 1.3}) EXPECT_NEAR(s.EvaluateRelative(x)(0), poly(x), 1e-6);
  EXPECT_NEAR(s.EvaluateRelative(0.7, 2)(0), 1.4, 1e-4);
}

INSTANTIATE_TEST_SUITE_P(Orders, SplineOrderTest, ::testing::Values(4, 6));

TEST(UniformBSpline, LocateRejectsOutsideRange) {
  const UniformBSpline s = RandomSpline(4, 1, 4);
  int seg;
  double u;
  EXPECT_FALSE(s.Locate(-1e-9, &seg, &u));
  EXPECT_TRUE(s.Locate(0.0, &seg, &u));
  EXPECT_EQ(seg, 0);
  EXPECT_FALSE(s.Locate(s.num_segments() * s.dt_s(), &seg, &u));
  EXPECT_FALSE(s.Locate(std::nan(""), &seg, &u));
}

TEST(UniformBSpline, CoveringContainsBothEnds) {
  const UniformBSpline s = UniformBSpline::Covering(6, 3, 100, 100 + 999'999'999, 10'000'000);
  int seg;
  double u;
  EXPECT_TRUE(s.Locate(s.RelativeSeconds(100), &seg, &u));
  EXPECT_TRUE(s.Locate(s.RelativeSeconds(100 + 999'999'999), &seg, &u));
}

}  // namespace
}  // namespace vical

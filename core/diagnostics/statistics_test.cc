// Chi-square tail probabilities against tabulated values, and Holm's adjustment.
#include <gtest/gtest.h>

#include <cmath>

#include "core/diagnostics/score_statistics.h"
#include "core/diagnostics/statistics.h"

namespace vical {
namespace {

TEST(ChiSquare, MatchesTabulatedQuantiles) {
  // Upper 5 % and 1 % points of the chi-square distribution (standard tables).
  EXPECT_NEAR(ChiSquareSurvival(3.841459, 1), 0.05, 1e-6);
  EXPECT_NEAR(ChiSquareSurvival(6.634897, 1), 0.01, 1e-6);
  EXPECT_NEAR(ChiSquareSurvival(12.591587, 6), 0.05, 1e-6);
  EXPECT_NEAR(ChiSquareSurvival(16.811894, 6), 0.01, 1e-6);
  EXPECT_NEAR(ChiSquareSurvival(21.665994, 9), 0.01, 1e-6);
  // Small x uses the series, large x the continued fraction; both meet at x = a + 1.
  EXPECT_NEAR(ChiSquareSurvival(0.5, 3), 0.918891411, 1e-8);
  EXPECT_NEAR(ChiSquareSurvival(0.0, 3), 1.0, 1e-15);
  EXPECT_NEAR(ChiSquareQuantileUpper(0.01, 6), 16.811894, 1e-5);
}

TEST(ChiSquare, LogTailIsFiniteWhereThePValueUnderflows) {
  // For 2 dof the tail is exp(-x/2) exactly.
  EXPECT_NEAR(Log10ChiSquareSurvival(2000.0, 2), -1000.0 / std::log(10.0), 1e-9);
  EXPECT_TRUE(std::isfinite(Log10ChiSquareSurvival(5000.0, 6)));
  EXPECT_LT(Log10ChiSquareSurvival(5000.0, 6), -1000.0);
}

TEST(Holm, AdjustsStepDownAndStaysMonotone) {
  std::vector<ScoreTestResult> t(3);
  t[0].log10_p = std::log10(0.01);
  t[1].log10_p = std::log10(0.04);
  t[2].log10_p = std::log10(0.03);
  AdjustHolm(&t);
  // Sorted: 0.01 * 3 = 0.03; 0.03 * 2 = 0.06; 0.04 * 1 = 0.04 -> monotone 0.06.
  EXPECT_NEAR(std::pow(10, t[0].log10_p_adjusted), 0.03, 1e-12);
  EXPECT_NEAR(std::pow(10, t[2].log10_p_adjusted), 0.06, 1e-12);
  EXPECT_NEAR(std::pow(10, t[1].log10_p_adjusted), 0.06, 1e-12);
}

}  // namespace
}  // namespace vical

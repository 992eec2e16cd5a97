// Chi-square tail probabilities against tabulated values, Holm's adjustment, and Welch's spectrum
// (its FFT against the definition).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <random>
#include <vector>

#include "core/diagnostics/residual_analysis.h"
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

// Welch's estimate by its definition: Hann window, segment mean removed, |DFT|^2 / sum(w^2).
std::vector<double> WelchByDefinition(const std::vector<double>& x, int L) {
  std::vector<double> psd(L / 2 + 1, 0.0), w(L);
  double w2 = 0;
  for (int i = 0; i < L; ++i) w2 += (w[i] = 0.5 - 0.5 * std::cos(2 * M_PI * i / L)) * w[i];
  int segments = 0;
  for (size_t start = 0; start + L <= x.size(); start += L / 2, ++segments) {
    double mean = 0;
    for (int i = 0; i < L; ++i) mean += x[start + i] / L;
    for (int f = 1; f <= L / 2; ++f) {
      std::complex<double> X = 0;
      for (int i = 0; i < L; ++i) X += (x[start + i] - mean) * w[i] * std::polar(1.0, -2 * M_PI * f * i / L);
      psd[f] += std::norm(X) / w2;
    }
  }
  for (double& p : psd) p /= segments;
  return psd;
}

TEST(WelchPsd, FftAndPlainDftAgreeWithTheDefinition) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  std::vector<double> x(1000);
  for (size_t i = 0; i < x.size(); ++i) x[i] = 0.3 * std::sin(0.9 * i) + n01(rng);
  for (int L : {64, 128, 60}) {  // radix 2 (FFT) and not (plain DFT)
    const std::vector<double> got = WelchPsd(x, L), want = WelchByDefinition(x, L);
    ASSERT_EQ(got.size(), want.size());
    for (size_t f = 1; f < got.size(); ++f) EXPECT_NEAR(got[f], want[f], 1e-10 * (1 + want[f])) << "L " << L << " bin " << f;
  }
  EXPECT_TRUE(WelchPsd(x, 2048).empty());
}

TEST(WelchPsd, WhiteNoiseIsFlatAtItsVarianceAndASinePeaksAtItsBin) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n01;
  std::vector<double> x(200000);
  for (double& v : x) v = 2.0 * n01(rng);
  const std::vector<double> psd = WelchPsd(x, 256);
  // The expected |X_f|^2 / sum(w^2) is the variance (4) in every bin; the mean over 128 bins of
  // ~1560 half-overlapping segments has a standard error of about 0.3 % (0.012): 0.05 is 4 sigma.
  double mean = 0;
  for (size_t f = 1; f < psd.size(); ++f) mean += psd[f] / (psd.size() - 1);
  EXPECT_NEAR(mean, 4.0, 0.05);
  std::vector<double> s(4096);
  for (size_t i = 0; i < s.size(); ++i) s[i] = std::sin(2 * M_PI * 37.0 * i / 256);
  const std::vector<double> ps = WelchPsd(s, 256);
  EXPECT_EQ(std::max_element(ps.begin(), ps.end()) - ps.begin(), 37);
}

}  // namespace
}  // namespace vical

namespace vical {
namespace {

TEST(Median, OddEvenAndEmpty) {
  EXPECT_EQ(Median({3, 1, 2}), 2);
  EXPECT_EQ(Median({4, 1, 3, 2}), 2.5);
  EXPECT_EQ(Median({5}), 5);
  EXPECT_TRUE(std::isnan(Median({})));
}

}  // namespace
}  // namespace vical

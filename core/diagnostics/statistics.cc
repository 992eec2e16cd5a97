#include "core/diagnostics/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace vical {

// Series for the lower function P when x < a + 1, Lentz's continued fraction for Q otherwise
// (the standard pair of expansions of the incomplete gamma function).
double LogUpperRegularizedGamma(double a, double x) {
  if (x <= 0) return 0.0;  // Q(a, 0) = 1
  const double log_prefactor = a * std::log(x) - x - std::lgamma(a);
  constexpr double kEps = 1e-15;
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 10000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * kEps) break;
    }
    const double P = std::exp(log_prefactor) * sum;
    return std::log1p(-std::min(P, 1.0 - 1e-300));
  }
  const double tiny = std::numeric_limits<double>::min() / kEps;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < kEps) break;
  }
  return log_prefactor + std::log(h);
}

double ChiSquareSurvival(double x, double dof) { return std::exp(LogUpperRegularizedGamma(0.5 * dof, 0.5 * x)); }

double Log10ChiSquareSurvival(double x, double dof) {
  return LogUpperRegularizedGamma(0.5 * dof, 0.5 * x) / std::log(10.0);
}

double ChiSquareQuantileUpper(double p, double dof) {
  const double target = std::log(p);
  double lo = 0.0, hi = dof + 10.0;
  while (LogUpperRegularizedGamma(0.5 * dof, 0.5 * hi) > target) hi *= 2.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (LogUpperRegularizedGamma(0.5 * dof, 0.5 * mid) > target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::vector<double> HolmAdjustLog10(const std::vector<double>& log10_p) {
  const size_t K = log10_p.size();
  std::vector<size_t> order(K);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return log10_p[a] < log10_p[b]; });
  std::vector<double> out(K);
  double running = -std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < K; ++i) {
    running = std::max(running, std::min(0.0, log10_p[order[i]] + std::log10(static_cast<double>(K - i))));
    out[order[i]] = running;
  }
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + h, v.end());
  if (v.size() % 2) return v[h];
  return 0.5 * (v[h] + *std::max_element(v.begin(), v.begin() + h));
}

}  // namespace vical

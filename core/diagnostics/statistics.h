#pragma once
// Distribution functions the diagnostics need, in log space where p-values underflow, and the
// sample median.
#include <vector>

namespace vical {

// ln Q(a, x): the regularised upper incomplete gamma function, Q(a, x) = Gamma(a, x) / Gamma(a).
double LogUpperRegularizedGamma(double a, double x);

// Upper tail of the chi-square distribution with `dof` degrees of freedom: P(X >= x), and its
// base-10 logarithm (finite where the p-value itself underflows to 0).
double ChiSquareSurvival(double x, double dof);
double Log10ChiSquareSurvival(double x, double dof);

// The chi-square quantile: the x with ChiSquareSurvival(x, dof) = p (bisection on the log tail).
double ChiSquareQuantileUpper(double p, double dof);

// Holm's step-down adjustment of a family of base-10 log p-values: the i-th smallest (i from 0)
// times (K - i), made monotone, at most 1.
std::vector<double> HolmAdjustLog10(const std::vector<double>& log10_p);

// The median of `values` (the mean of the two middle ones for an even count); NaN for none.
double Median(std::vector<double> values);

}  // namespace vical

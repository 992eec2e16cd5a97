#include "core/spline/uniform_bspline.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>

#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {
namespace {

// Polynomials in u as coefficient vectors (index n = power of u).
using Poly = std::vector<double>;

Poly Add(const Poly& a, const Poly& b) {
  Poly r(std::max(a.size(), b.size()), 0.0);
  for (size_t i = 0; i < a.size(); ++i) r[i] += a[i];
  for (size_t i = 0; i < b.size(); ++i) r[i] += b[i];
  return r;
}

// (c0 + c1 u) * p
Poly MulLinear(double c0, double c1, const Poly& p) {
  Poly r(p.size() + 1, 0.0);
  for (size_t i = 0; i < p.size(); ++i) {
    r[i] += c0 * p[i];
    r[i + 1] += c1 * p[i];
  }
  return r;
}

// Blending matrix of the uniform B-spline of order k, from the Cox-de Boor recursion on integer
// knots: N_{i,1}(x) = [i <= x < i+1],
//   N_{i,p}(x) = (x - i)/(p-1) N_{i,p-1}(x) + (i + p - x)/(p-1) N_{i+1,p-1}(x),
// restricted to the segment x = u + k - 1, u in [0, 1), where N_{0..k-1,k} are non-zero.
Eigen::MatrixXd BlendingMatrix(int k) {
  const int n_basis = 2 * k;  // enough order-1 functions for the recursion
  std::vector<Poly> N(n_basis);
  for (int i = 0; i < n_basis; ++i) N[i] = Poly{i == k - 1 ? 1.0 : 0.0};
  for (int p = 2; p <= k; ++p) {
    std::vector<Poly> next(n_basis);
    for (int i = 0; i + 1 < n_basis; ++i) {
      const double s = 1.0 / (p - 1);
      // (x - i) = u + (k - 1 - i);  (i + p - x) = (i + p - k + 1) - u
      next[i] = Add(MulLinear((k - 1 - i) * s, s, N[i]),
                    MulLinear((i + p - k + 1) * s, -s, N[i + 1]));
    }
    next[n_basis - 1] = Poly{0.0};
    N = std::move(next);
  }
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(k, k);
  for (int j = 0; j < k; ++j)
    for (int n = 0; n < k && n < static_cast<int>(N[j].size()); ++n) M(j, n) = N[j][n];
  return M;
}

}  // namespace

UniformBSpline::UniformBSpline(int order, int dim, int64_t t0_ns, int64_t dt_ns, int num_knots)
    : order_(order), dim_(dim), num_knots_(num_knots), t0_ns_(t0_ns), dt_ns_(dt_ns) {
  VICAL_CHECK(order >= 2 && order <= kMaxOrder);
  VICAL_CHECK(dim >= 1);
  VICAL_CHECK(dt_ns > 0);
  VICAL_CHECK(num_knots >= order);
  dt_s_ = NsToSeconds(dt_ns);
  blend_ = BlendingMatrix(order);
  knots_.assign(static_cast<size_t>(num_knots) * dim, 0.0);
}

UniformBSpline UniformBSpline::Covering(int order, int dim, int64_t t_begin_ns, int64_t t_end_ns,
                                        int64_t dt_ns) {
  VICAL_CHECK(t_end_ns >= t_begin_ns);
  const int64_t segments = (t_end_ns - t_begin_ns) / dt_ns + 1;  // end strictly inside
  return UniformBSpline(order, dim, t_begin_ns, dt_ns, static_cast<int>(segments) + order - 1);
}

double UniformBSpline::RelativeSeconds(int64_t t_ns) const { return NsToSeconds(t_ns - t0_ns_); }

bool UniformBSpline::Locate(double t_rel_s, int* segment, double* u) const {
  const double x = t_rel_s / dt_s_;
  const double s = std::floor(x);
  if (!(s >= 0.0) || s >= num_segments()) return false;  // also rejects NaN
  *segment = static_cast<int>(s);
  *u = x - s;
  return true;
}

void UniformBSpline::Weights(double u, int derivative, double* w) const {
  // d^m/du^m u^n = n!/(n-m)! u^(n-m) (the powers by multiplication: this runs in every factor
  // evaluation, and std::pow's general path cost 3 % of a calibration)
  double basis[kMaxOrder];
  double u_power = 1.0;  // u^(n - derivative)
  for (int n = 0; n < order_; ++n) {
    if (n < derivative) {
      basis[n] = 0.0;
      continue;
    }
    double f = 1.0;
    for (int q = n - derivative + 1; q <= n; ++q) f *= q;
    basis[n] = f * u_power;
    u_power *= u;
  }
  double scale = 1.0;  // dt^-derivative
  for (int m = 0; m < derivative; ++m) scale /= dt_s_;
  for (int j = 0; j < order_; ++j) {
    double s = 0.0;
    for (int n = derivative; n < order_; ++n) s += blend_(j, n) * basis[n];
    w[j] = s * scale;
  }
}

Eigen::VectorXd UniformBSpline::EvaluateRelative(double t_rel_s, int derivative) const {
  int seg;
  double u;
  VICAL_CHECK_MSG(Locate(t_rel_s, &seg, &u), "time " << t_rel_s << " s outside the spline");
  double w[kMaxOrder];
  Weights(u, derivative, w);
  Eigen::VectorXd v = Eigen::VectorXd::Zero(dim_);
  for (int j = 0; j < order_; ++j) v += w[j] * Eigen::Map<const Eigen::VectorXd>(knot(seg + j), dim_);
  return v;
}

Eigen::VectorXd UniformBSpline::Evaluate(int64_t t_ns, int derivative) const {
  return EvaluateRelative(RelativeSeconds(t_ns), derivative);
}

void FitSpline(const std::vector<int64_t>& t_ns, const Eigen::MatrixXd& values, double smoothing,
               UniformBSpline* spline) {
  const int D = spline->dim(), k = spline->order(), n = spline->num_knots();
  VICAL_CHECK(values.rows() == D && values.cols() == static_cast<int>(t_ns.size()));
  // The normal equations decouple per dimension: one n x n banded system, D right-hand sides.
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, D);
  double w[UniformBSpline::kMaxOrder];
  for (size_t s = 0; s < t_ns.size(); ++s) {
    int seg;
    double u;
    if (!spline->Locate(spline->RelativeSeconds(t_ns[s]), &seg, &u)) continue;
    spline->Weights(u, 0, w);
    for (int a = 0; a < k; ++a) {
      for (int b = 0; b < k; ++b) trip.emplace_back(seg + a, seg + b, w[a] * w[b]);
      rhs.row(seg + a) += w[a] * values.col(s).transpose();
    }
  }
  for (int j = 0; j + 1 < n; ++j) {
    trip.emplace_back(j, j, smoothing);
    trip.emplace_back(j + 1, j + 1, smoothing);
    trip.emplace_back(j, j + 1, -smoothing);
    trip.emplace_back(j + 1, j, -smoothing);
  }
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  if (ldlt.info() != Eigen::Success) VICAL_THROW("spline fit: normal equations are singular");
  const Eigen::MatrixXd c = ldlt.solve(rhs);
  for (int j = 0; j < n; ++j) spline->knot_vector(j) = c.row(j).transpose();
}

}  // namespace vical

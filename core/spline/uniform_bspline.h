#pragma once
// Uniform B-spline of order k (degree k-1) with values in R^D.
//
// Segment i covers [t0 + i dt, t0 + (i+1) dt) and is a weighted sum of knots i .. i+k-1:
//   x(t) = sum_j B_j(u) c_{i+j},  u = (t - t0)/dt - i in [0, 1).
// The blending matrix M (k x k) gives B_j(u) = sum_n M(j, n) u^n; it is built once from the
// Cox-de Boor recursion. Derivatives scale by dt^-m. The spline is linear in its knots, which
// the estimator exploits: a residual's Jacobian with respect to knot c_{i+j} is its Jacobian
// with respect to the evaluated derivative m times the scalar weight B_j^(m)(u) / dt^m.
//
// The pose of the IMU uses two such splines sharing their knot times: a rotation-vector spline
// (R_target_imu(t) = R_ref Exp(phi(t))) and a translation spline (p_target_imu(t)); see
// core/estimator/pose_spline.h.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace vical {

class UniformBSpline {
 public:
  static constexpr int kMaxOrder = 8;

  UniformBSpline() = default;
  // A spline of `order` with `num_knots` knots of dimension `dim`, first segment starting at
  // t0_ns, knot spacing dt_ns. Knots start at zero.
  UniformBSpline(int order, int dim, int64_t t0_ns, int64_t dt_ns, int num_knots);

  // The smallest spline of the given order and knot spacing whose valid range covers
  // [t_begin_ns, t_end_ns].
  static UniformBSpline Covering(int order, int dim, int64_t t_begin_ns, int64_t t_end_ns,
                                 int64_t dt_ns);

  int order() const { return order_; }
  int dim() const { return dim_; }
  int num_knots() const { return num_knots_; }
  int num_segments() const { return num_knots_ - order_ + 1; }
  int64_t t0_ns() const { return t0_ns_; }
  int64_t dt_ns() const { return dt_ns_; }
  double dt_s() const { return dt_s_; }
  // Valid range is [t0_ns, end_ns()).
  int64_t end_ns() const { return t0_ns_ + static_cast<int64_t>(num_segments()) * dt_ns_; }

  double* knot(int i) { return knots_.data() + static_cast<size_t>(i) * dim_; }
  const double* knot(int i) const { return knots_.data() + static_cast<size_t>(i) * dim_; }
  Eigen::Map<Eigen::VectorXd> knot_vector(int i) { return {knot(i), dim_}; }
  std::vector<double>& knot_storage() { return knots_; }

  // Locates a time given in seconds since t0 (the estimator adds a time offset in seconds):
  // segment index and normalised time u in [0, 1). Returns false outside the valid range.
  bool Locate(double t_rel_s, int* segment, double* u) const;
  double RelativeSeconds(int64_t t_ns) const;

  // The k weights of derivative `derivative` at normalised time u, already scaled by dt^-m.
  void Weights(double u, int derivative, double* w) const;

  // Value or derivative at absolute time t_ns (must be in the valid range).
  Eigen::VectorXd Evaluate(int64_t t_ns, int derivative = 0) const;
  Eigen::VectorXd EvaluateRelative(double t_rel_s, int derivative = 0) const;

  const Eigen::MatrixXd& blending_matrix() const { return blend_; }

 private:
  int order_ = 0, dim_ = 0, num_knots_ = 0;
  int64_t t0_ns_ = 0, dt_ns_ = 1;
  double dt_s_ = 1e-9;
  Eigen::MatrixXd blend_;  // order x order: B_j(u) = sum_n blend_(j, n) u^n
  std::vector<double> knots_;
};

// Least-squares fit of a spline to samples (t_ns[i], values.col(i)), minimising
//   sum_i |x(t_i) - y_i|^2 + smoothing * sum_j |c_{j+1} - c_j|^2
// where the small smoothing term determines knots that no sample constrains.
void FitSpline(const std::vector<int64_t>& t_ns, const Eigen::MatrixXd& values, double smoothing,
               UniformBSpline* spline);

}  // namespace vical

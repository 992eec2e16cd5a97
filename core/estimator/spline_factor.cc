#include "core/estimator/spline_factor.h"

#include <Eigen/Core>
#include <cmath>

#include "core/util/error.h"

namespace vical {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::unique_ptr<SplineFactor> SplineFactor::Create(SplineFactorSpec spec) {
  VICAL_CHECK(spec.inner);
  std::unique_ptr<SplineFactor> f(new SplineFactor());
  const auto& inner_sizes = spec.inner->parameter_block_sizes();
  VICAL_CHECK(inner_sizes.size() == spec.terms.size() + spec.static_blocks.size());
  bool any_shifted = false;
  int block = 0;
  for (size_t j = 0; j < spec.terms.size(); ++j) {
    Term t;
    t.spec = spec.terms[j];
    UniformBSpline* s = t.spec.spline;
    VICAL_CHECK(s && !t.spec.derivatives.empty());
    t.t_rel_s = s->RelativeSeconds(t.spec.t_ns);
    double lo = t.t_rel_s, hi = t.t_rel_s;
    if (t.spec.shifted) {
      VICAL_CHECK(spec.time_offset);
      any_shifted = true;
      lo += spec.offset_center_s - spec.offset_padding_s;
      hi += spec.offset_center_s + spec.offset_padding_s;
    }
    int seg_lo, seg_hi;
    double u;
    if (!s->Locate(lo, &seg_lo, &u) || !s->Locate(hi, &seg_hi, &u)) return nullptr;
    t.first_segment = seg_lo;
    t.num_knots = seg_hi - seg_lo + s->order();
    t.first_block = block;
    for (int k = 0; k < t.num_knots; ++k) {
      f->mutable_parameter_block_sizes()->push_back(s->dim());
      f->blocks_.push_back(s->knot(seg_lo + k));
    }
    block += t.num_knots;
    t.state_block = static_cast<int>(j);
    t.state_size = s->dim() * static_cast<int>(t.spec.derivatives.size());
    VICAL_CHECK_MSG(inner_sizes[j] == t.state_size, "inner block " << j << " has size "
                                                                     << inner_sizes[j]);
    for (int d : t.spec.derivatives) t.max_derivative = std::max(t.max_derivative, d);
    f->terms_.push_back(std::move(t));
  }
  f->first_static_block_ = block;
  for (size_t i = 0; i < spec.static_blocks.size(); ++i) {
    VICAL_CHECK(inner_sizes[spec.terms.size() + i] == spec.static_blocks[i].second);
    f->mutable_parameter_block_sizes()->push_back(spec.static_blocks[i].second);
    f->blocks_.push_back(spec.static_blocks[i].first);
    ++block;
  }
  if (any_shifted) {
    f->offset_block_ = block;
    f->mutable_parameter_block_sizes()->push_back(1);
    f->blocks_.push_back(spec.time_offset);
  }
  f->static_blocks_ = std::move(spec.static_blocks);
  f->set_num_residuals(spec.inner->num_residuals());
  f->inner_ = std::move(spec.inner);
  return f;
}

bool SplineFactor::Evaluate(double const* const* parameters, double* residuals,
                            double** jacobians) const {
  const int R = num_residuals();
  const double d = offset_block_ >= 0 ? parameters[offset_block_][0] : 0.0;
  const size_t n_terms = terms_.size();

  // Evaluated states, and for shifted terms their time derivatives (for d(state)/dd).
  std::vector<std::vector<double>> states(n_terms), state_rates(n_terms);
  // Weights per term: weights[j][m * order + i] for derivative m = 0..max_derivative+1.
  std::vector<std::vector<double>> weights(n_terms);
  std::vector<int> local_segment(n_terms);
  for (size_t j = 0; j < n_terms; ++j) {
    const Term& t = terms_[j];
    const UniformBSpline& s = *t.spec.spline;
    const int k = s.order(), D = s.dim();
    int seg;
    double u;
    if (!s.Locate(t.t_rel_s + (t.spec.shifted ? d : 0.0), &seg, &u)) return false;
    const int local = seg - t.first_segment;
    if (local < 0 || local + k > t.num_knots) return false;  // offset left the padded interval
    local_segment[j] = local;
    const int n_deriv = t.max_derivative + 2;
    weights[j].resize(static_cast<size_t>(n_deriv) * k);
    for (int m = 0; m < n_deriv; ++m) s.Weights(u, m, &weights[j][m * k]);
    states[j].assign(t.state_size, 0.0);
    if (t.spec.shifted) state_rates[j].assign(t.state_size, 0.0);
    for (size_t q = 0; q < t.spec.derivatives.size(); ++q) {
      const int m = t.spec.derivatives[q];
      for (int i = 0; i < k; ++i) {
        const double* c = parameters[t.first_block + local + i];
        const double w = weights[j][m * k + i];
        const double w1 = weights[j][(m + 1) * k + i];
        for (int a = 0; a < D; ++a) {
          states[j][q * D + a] += w * c[a];
          if (t.spec.shifted) state_rates[j][q * D + a] += w1 * c[a];
        }
      }
    }
  }

  std::vector<const double*> inner_params;
  inner_params.reserve(n_terms + static_blocks_.size());
  for (size_t j = 0; j < n_terms; ++j) inner_params.push_back(states[j].data());
  for (size_t i = 0; i < static_blocks_.size(); ++i)
    inner_params.push_back(parameters[first_static_block_ + i]);

  if (!jacobians) return inner_->Evaluate(inner_params.data(), residuals, nullptr);

  // Inner Jacobians: state blocks always (needed for knots and the offset), static blocks
  // straight into the output.
  std::vector<std::vector<double>> inner_jac_storage(n_terms);
  std::vector<double*> inner_jacs(n_terms + static_blocks_.size(), nullptr);
  bool need_offset = offset_block_ >= 0 && jacobians[offset_block_];
  for (size_t j = 0; j < n_terms; ++j) {
    inner_jac_storage[j].resize(static_cast<size_t>(R) * terms_[j].state_size);
    inner_jacs[j] = inner_jac_storage[j].data();
  }
  for (size_t i = 0; i < static_blocks_.size(); ++i)
    inner_jacs[n_terms + i] = jacobians[first_static_block_ + i];
  if (!inner_->Evaluate(inner_params.data(), residuals, inner_jacs.data())) return false;

  if (need_offset) std::fill(jacobians[offset_block_], jacobians[offset_block_] + R, 0.0);
  for (size_t j = 0; j < n_terms; ++j) {
    const Term& t = terms_[j];
    const UniformBSpline& s = *t.spec.spline;
    const int k = s.order(), D = s.dim();
    const Eigen::Map<const RowMajorMatrix> J(inner_jac_storage[j].data(), R, t.state_size);
    for (int b = 0; b < t.num_knots; ++b) {
      double* out = jacobians[t.first_block + b];
      if (!out) continue;
      Eigen::Map<RowMajorMatrix> Jk(out, R, D);
      Jk.setZero();
      const int i = b - local_segment[j];
      if (i < 0 || i >= k) continue;  // padding knot outside the current support
      for (size_t q = 0; q < t.spec.derivatives.size(); ++q) {
        const double w = weights[j][t.spec.derivatives[q] * k + i];
        Jk.noalias() += w * J.middleCols(q * D, D);
      }
    }
    if (need_offset && t.spec.shifted) {
      Eigen::Map<Eigen::VectorXd> Jd(jacobians[offset_block_], R);
      Jd.noalias() += J * Eigen::Map<const Eigen::VectorXd>(state_rates[j].data(), t.state_size);
    }
  }
  return true;
}

}  // namespace vical

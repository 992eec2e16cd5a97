#include "core/estimator/spline_factor.h"

#include <Eigen/Core>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <mutex>

#include "core/estimator/graph.h"
#include "core/util/error.h"

namespace vical {

using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

const SplineFactor::Layout* SplineFactor::Layout::Intern(Layout layout) {
  // Few distinct layouts exist (one per measurement model and spline kind), all program constants:
  // kept for the life of the process.
  static std::mutex mutex;
  static std::vector<std::unique_ptr<const Layout>> known;
  const std::lock_guard<std::mutex> lock(mutex);
  for (const auto& l : known)
    if (l->shifted == layout.shifted && l->max_derivative == layout.max_derivative && l->entries == layout.entries)
      return l.get();
  known.push_back(std::make_unique<const Layout>(std::move(layout)));
  return known.back().get();
}

std::unique_ptr<SplineFactor> SplineFactor::Create(SplineFactorSpec spec) {
  VICAL_CHECK(spec.inner);
  std::unique_ptr<SplineFactor> f(new SplineFactor());
  const auto& inner_sizes = spec.inner->parameter_block_sizes();
  VICAL_CHECK(inner_sizes.size() == spec.terms.size() + spec.static_blocks.size());
  bool any_shifted = false;
  int block = 0;
  f->terms_.reserve(spec.terms.size());
  std::vector<int> seg_first(spec.terms.size());
  for (size_t j = 0; j < spec.terms.size(); ++j) {
    Term t;
    const SplineTerm& st = spec.terms[j];
    UniformBSpline* s = st.spline;
    VICAL_CHECK(s && !st.derivatives.empty());
    t.spline = s;
    t.t_rel_s = s->RelativeSeconds(st.t_ns);
    double lo = t.t_rel_s, hi = t.t_rel_s;
    if (st.shifted) {
      VICAL_CHECK(spec.time_offset);
      any_shifted = true;
      lo += spec.offset_center_s - spec.offset_padding_s;
      hi += spec.offset_center_s + spec.offset_padding_s;
      if (spec.exposure_time) {
        t.exposure_fraction = st.exposure_fraction;
        lo += std::min(0.0, st.exposure_fraction) * spec.exposure_max_s;
        hi += std::max(0.0, st.exposure_fraction) * spec.exposure_max_s;
      }
    }
    int seg_lo, seg_hi;
    double u;
    if (!s->Locate(lo, &seg_lo, &u) || !s->Locate(hi, &seg_hi, &u)) return nullptr;
    t.first_segment = seg_lo;
    t.num_knots = seg_hi - seg_lo + s->order();
    seg_first[j] = seg_lo;
    VICAL_CHECK(st.components.empty() || st.components.size() == st.derivatives.size());
    Layout layout;
    layout.shifted = st.shifted;
    for (size_t q = 0; q < st.derivatives.size(); ++q) {
      if (st.components.empty()) {
        for (int a = 0; a < s->dim(); ++a) layout.entries.push_back({st.derivatives[q], a});
      } else {
        for (int a : st.components[q]) {
          VICAL_CHECK(a >= 0 && a < s->dim());
          layout.entries.push_back({st.derivatives[q], a});
        }
      }
    }
    for (int d : st.derivatives) layout.max_derivative = std::max(layout.max_derivative, d);
    t.state_size = static_cast<int>(layout.entries.size());
    VICAL_CHECK_MSG(inner_sizes[j] == t.state_size, "inner block " << j << " has size " << inner_sizes[j]);
    t.layout = Layout::Intern(std::move(layout));
    f->terms_.push_back(t);
  }
  // The knots: terms of one spline share its blocks (Ceres refuses a parameter block twice in one
  // residual block), one contiguous run from the first knot any of them reaches to the last.
  std::vector<bool> placed(f->terms_.size(), false);
  for (size_t j = 0; j < f->terms_.size(); ++j) {
    if (placed[j]) continue;
    UniformBSpline* s = f->terms_[j].spline;
    int lo = seg_first[j], hi = seg_first[j] + f->terms_[j].num_knots;
    for (size_t i = j; i < f->terms_.size(); ++i)
      if (f->terms_[i].spline == s) lo = std::min(lo, seg_first[i]), hi = std::max(hi, seg_first[i] + f->terms_[i].num_knots);
    for (size_t i = j; i < f->terms_.size(); ++i)
      if (f->terms_[i].spline == s) {
        f->terms_[i].first_block = block + seg_first[i] - lo;
        placed[i] = true;
      }
    for (int k = lo; k < hi; ++k) {
      f->mutable_parameter_block_sizes()->push_back(s->dim());
      f->blocks_.push_back(s->knot(k));
    }
    block += hi - lo;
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
    ++block;
    if (spec.time_drift) {
      f->drift_block_ = block;
      f->drift_dt_s_ = spec.drift_dt_s;
      f->mutable_parameter_block_sizes()->push_back(1);
      f->blocks_.push_back(spec.time_drift);
      ++block;
    }
    if (spec.exposure_time) {
      f->exposure_block_ = block;
      f->mutable_parameter_block_sizes()->push_back(1);
      f->blocks_.push_back(spec.exposure_time);
    }
  }
  for (int s : inner_sizes) f->inner_cols_ += s;
  f->compressed_ = spec.compress && spec.inner->num_residuals() > f->inner_cols_ + 1;
  f->set_num_residuals(f->compressed_ ? f->inner_cols_ + 1 : spec.inner->num_residuals());
  f->mutable_parameter_block_sizes()->shrink_to_fit();  // kept for the factor's lifetime
  f->blocks_.shrink_to_fit();
  f->static_blocks_ = std::move(spec.static_blocks);
  f->inner_ = std::move(spec.inner);
  return f;
}

bool SplineFactor::EvaluateStates(double const* const* parameters, std::vector<std::vector<double>>* states,
                                  std::vector<std::vector<double>>* rates, std::vector<std::vector<double>>* weights,
                                  std::vector<int>* local_segment) const {
  const double d = (offset_block_ >= 0 ? parameters[offset_block_][0] : 0.0) +
                   (drift_block_ >= 0 ? parameters[drift_block_][0] * drift_dt_s_ : 0.0);
  const double te = exposure_block_ >= 0 ? parameters[exposure_block_][0] : 0.0;
  const size_t n_terms = terms_.size();
  states->resize(n_terms);
  rates->resize(n_terms);
  weights->resize(n_terms);
  local_segment->resize(n_terms);
  for (size_t j = 0; j < n_terms; ++j) {
    const Term& t = terms_[j];
    const Layout& layout = *t.layout;
    const UniformBSpline& s = *t.spline;
    const int k = s.order();
    int seg;
    double u;
    if (!s.Locate(t.t_rel_s + (layout.shifted ? d + t.exposure_fraction * te : 0.0), &seg, &u)) return false;
    const int local = seg - t.first_segment;
    if (local < 0 || local + k > t.num_knots) return false;  // offset left the padded interval
    (*local_segment)[j] = local;
    const int n_deriv = layout.max_derivative + 2;
    auto& w = (*weights)[j];
    w.resize(static_cast<size_t>(n_deriv) * k);
    for (int m = 0; m < n_deriv; ++m) s.Weights(u, m, &w[m * k]);
    auto& x = (*states)[j];
    auto& xr = (*rates)[j];
    x.assign(t.state_size, 0.0);
    if (layout.shifted) xr.assign(t.state_size, 0.0);
    for (int i = 0; i < k; ++i) {
      const double* c = parameters[t.first_block + local + i];
      for (size_t e = 0; e < layout.entries.size(); ++e) {
        const int m = layout.entries[e].derivative, a = layout.entries[e].component;
        x[e] += w[m * k + i] * c[a];
        if (layout.shifted) xr[e] += w[(m + 1) * k + i] * c[a];
      }
    }
  }
  return true;
}

void SplineFactor::InnerParameters(double const* const* parameters, const std::vector<std::vector<double>>& states,
                                   std::vector<const double*>* out) const {
  out->clear();
  for (const auto& s : states) out->push_back(s.data());
  for (size_t i = 0; i < static_blocks_.size(); ++i) out->push_back(parameters[first_static_block_ + i]);
}

namespace {
// Per-thread buffers for Evaluate (Ceres evaluates residual blocks from several threads); their
// capacity is kept from call to call, so the hot path does not allocate.
struct Scratch {
  std::vector<std::vector<double>> states, rates, weights, blocks_in;
  std::vector<int> local_segment, col_of;
  std::vector<double> r_in, J_in, J_shift;
  std::vector<double*> inner_jacs;
  std::vector<const double*> inner_params;
};
Scratch& ThreadScratch() {
  thread_local Scratch s;
  return s;
}
}  // namespace

bool SplineFactor::EvaluateRaw(double const* const* parameters, double* residuals) const {
  std::vector<std::vector<double>> states, rates, weights;
  std::vector<int> local;
  if (!EvaluateStates(parameters, &states, &rates, &weights, &local)) return false;
  std::vector<const double*> inner_params;
  InnerParameters(parameters, states, &inner_params);
  return inner_->Evaluate(inner_params.data(), residuals, nullptr);
}

bool SplineFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  Scratch& sc = ThreadScratch();
  auto& states = sc.states;
  auto& rates = sc.rates;
  auto& weights = sc.weights;
  auto& local_segment = sc.local_segment;
  if (!EvaluateStates(parameters, &states, &rates, &weights, &local_segment)) return false;
  auto& inner_params = sc.inner_params;
  InnerParameters(parameters, states, &inner_params);
  const size_t n_terms = terms_.size();
  const int R_in = inner_->num_residuals();
  const int R = num_residuals();

  if (!jacobians && !compressed_) return inner_->Evaluate(inner_params.data(), residuals, nullptr);
  double* r_in = residuals;
  if (compressed_) {
    sc.r_in.resize(R_in);
    r_in = sc.r_in.data();
  }
  if (!jacobians) {
    // Only the cost is needed: any vector with the norm of the inner residual will do.
    if (!inner_->Evaluate(inner_params.data(), r_in, nullptr)) return false;
    residuals[0] = Eigen::Map<const Eigen::VectorXd>(r_in, R_in).norm();
    std::fill(residuals + 1, residuals + R, 0.0);
    return true;
  }

  // Inner Jacobian [J_states J_static], R_in x inner_cols_, row-major, block by block.
  const auto& sizes = inner_->parameter_block_sizes();
  const size_t nb = inner_params.size();
  auto& blocks_in = sc.blocks_in;
  auto& inner_jacs = sc.inner_jacs;
  auto& col_of = sc.col_of;
  blocks_in.resize(nb);
  inner_jacs.resize(nb);
  col_of.resize(nb);
  for (size_t b = 0; b < nb; ++b) {
    blocks_in[b].resize(static_cast<size_t>(R_in) * sizes[b]);
    inner_jacs[b] = blocks_in[b].data();
  }
  if (!inner_->Evaluate(inner_params.data(), r_in, inner_jacs.data())) return false;
  sc.J_in.resize(static_cast<size_t>(R_in) * inner_cols_);
  Eigen::Map<RowMajorMatrix> J_in(sc.J_in.data(), R_in, inner_cols_);
  int col = 0;
  for (size_t b = 0; b < nb; ++b) {
    col_of[b] = col;
    J_in.middleCols(col, sizes[b]) = Eigen::Map<const RowMajorMatrix>(blocks_in[b].data(), R_in, sizes[b]);
    col += sizes[b];
  }

  // J: the rows Ceres sees (compressed or not) with respect to the inner columns.
  RowMajorMatrix J_compressed;
  if (compressed_) {
    const Eigen::Map<const Eigen::VectorXd> r(r_in, R_in);
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(J_in);
    Eigen::VectorXd qtr = r;
    qtr.applyOnTheLeft(qr.householderQ().transpose());
    const int C = inner_cols_;
    Eigen::Map<Eigen::VectorXd> out(residuals, R);
    out.head(C) = qtr.head(C);
    out[C] = std::sqrt(std::max(0.0, r.squaredNorm() - qtr.head(C).squaredNorm()));
    J_compressed = RowMajorMatrix::Zero(R, C);
    J_compressed.topRows(C) = qr.matrixQR().topRows(C).triangularView<Eigen::Upper>();
  }
  const Eigen::Map<const RowMajorMatrix> J(compressed_ ? J_compressed.data() : sc.J_in.data(), R, inner_cols_);

  // The Jacobian with respect to the shift: into the offset's block, or a scratch column if only the
  // drift's is requested.
  const bool need_drift = drift_block_ >= 0 && jacobians[drift_block_];
  const bool need_offset = offset_block_ >= 0 && (jacobians[offset_block_] || need_drift);
  double* J_exposure = exposure_block_ >= 0 ? jacobians[exposure_block_] : nullptr;
  if (J_exposure) std::fill(J_exposure, J_exposure + R, 0.0);
  double* J_shift = nullptr;
  if (need_offset) {
    J_shift = jacobians[offset_block_];
    if (!J_shift) {
      sc.J_shift.resize(R);
      J_shift = sc.J_shift.data();
    }
    std::fill(J_shift, J_shift + R, 0.0);
  }
  // Knot blocks may be shared by terms of one spline: cleared once, then each term adds its part.
  for (int b = 0; b < first_static_block_; ++b)
    if (jacobians[b]) std::fill(jacobians[b], jacobians[b] + static_cast<size_t>(R) * parameter_block_sizes()[b], 0.0);
  for (size_t j = 0; j < n_terms; ++j) {
    const Term& t = terms_[j];
    const Layout& layout = *t.layout;
    const UniformBSpline& s = *t.spline;
    const int k = s.order(), D = s.dim();
    const auto Jj = J.middleCols(col_of[j], t.state_size);
    for (int i = 0; i < k; ++i) {  // the knots of the current support
      double* out = jacobians[t.first_block + local_segment[j] + i];
      if (!out) continue;
      Eigen::Map<RowMajorMatrix> Jk(out, R, D);
      for (size_t e = 0; e < layout.entries.size(); ++e)
        Jk.col(layout.entries[e].component) += weights[j][layout.entries[e].derivative * k + i] * Jj.col(e);
    }
    if (need_offset && layout.shifted) {
      Eigen::Map<Eigen::VectorXd> Jd(J_shift, R);
      Jd.noalias() += Jj * Eigen::Map<const Eigen::VectorXd>(rates[j].data(), t.state_size);
    }
    if (J_exposure && layout.shifted && t.exposure_fraction != 0) {
      Eigen::Map<Eigen::VectorXd> Je(J_exposure, R);
      Je.noalias() += t.exposure_fraction * (Jj * Eigen::Map<const Eigen::VectorXd>(rates[j].data(), t.state_size));
    }
  }
  if (need_drift)
    for (int r = 0; r < R; ++r) jacobians[drift_block_][r] = drift_dt_s_ * J_shift[r];
  for (size_t i = 0; i < static_blocks_.size(); ++i) {
    double* out = jacobians[first_static_block_ + i];
    if (!out) continue;
    const size_t b = n_terms + i;
    Eigen::Map<RowMajorMatrix>(out, R, sizes[b]) = J.middleCols(col_of[b], sizes[b]);
  }
  return true;
}

bool AddSplineFactor(SplineFactorSpec spec, const std::string& kind, int num_measurements,
                     int measurement_dim, double sigma, EstimatorGraph* graph) {
  const int64_t t_ns = spec.terms.empty() ? 0 : spec.terms[0].t_ns;
  auto f = SplineFactor::Create(std::move(spec));
  if (!f) return false;
  Factor factor;
  factor.t_ns = t_ns;
  factor.kind = kind;
  factor.num_measurements = num_measurements;
  factor.measurement_dim = measurement_dim;
  factor.sigma = sigma;
  factor.blocks = f->TakeBlocks();
  factor.cost = std::move(f);
  graph->AddFactor(std::move(factor));
  return true;
}

}  // namespace vical

#include "core/solver/normal_equations.h"

#include <cholmod.h>

#include <algorithm>
#include <atomic>
#include <climits>
#include <numeric>
#include <thread>
#include <unordered_map>

#include "core/geometry/manifolds.h"
#include "core/solver/block_cholesky.h"
#include "core/solver/parallel.h"
#include "core/util/error.h"
#include "core/util/progress.h"

namespace vical {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// ---------------------------------------------------------------------------------------------
// FactorEvaluator

FactorEvaluator::FactorEvaluator(const EstimatorGraph& graph, int num_threads)
    : graph_(&graph), num_threads_(std::max(1, num_threads)) {
  const auto& vars = graph.variables();
  const auto& factors = graph.factors();
  std::vector<size_t> order;
  for (size_t i = 0; i < vars.size(); ++i)
    if (graph.IsFree(vars[i])) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return vars[a].order_key < vars[b].order_key; });
  std::unordered_map<const double*, int> block_of;  // a free variable's data -> its block
  for (size_t i : order) {
    const Variable& v = vars[i];
    Block b;
    b.variable = &v;
    b.offset = n_;
    b.tangent = v.tangent_size();
    if (v.manifold == ManifoldKind::kRotation) manifolds_.push_back(MakeRotationManifold());
    else if (v.manifold == ManifoldKind::kFixedNorm) manifolds_.push_back(MakeFixedNormManifold());
    if (v.manifold != ManifoldKind::kEuclidean) b.manifold = manifolds_.back().get();
    block_of[v.data] = static_cast<int>(blocks_.size());
    blocks_.push_back(b);
    n_ += b.tangent;
  }
  const int B = static_cast<int>(blocks_.size());
  first_param_.reserve(factors.size() + 1);
  std::vector<int> first_block(factors.size(), B);  // the lowest block a factor touches: its place in time
  std::vector<double> work(factors.size());
  double total = 0;
  for (size_t fi = 0; fi < factors.size(); ++fi) {
    first_param_.push_back(param_block_.size());
    int t = 0;
    for (double* p : factors[fi].blocks) {
      const auto it = block_of.find(p);
      param_block_.push_back(it == block_of.end() ? -1 : it->second);
      if (it == block_of.end()) continue;
      first_block[fi] = std::min(first_block[fi], it->second);
      t += blocks_[it->second].tangent;
    }
    // Each part gets about the same work: residuals x coordinates^2, the J^T J products.
    work[fi] = static_cast<double>(factors[fi].cost->num_residuals()) * (1.0 + t) * (1.0 + t);
    total += work[fi];
  }
  first_param_.push_back(param_block_.size());
  std::vector<size_t> by_time(factors.size());
  std::iota(by_time.begin(), by_time.end(), 0);
  std::stable_sort(by_time.begin(), by_time.end(), [&](size_t a, size_t b) { return first_block[a] < first_block[b]; });
  const int T = ThreadsFor(factors.size(), num_threads_);
  parts_.assign(T, {});
  double done = 0;
  for (size_t fi : by_time) {
    parts_[std::min(T - 1, static_cast<int>(done / total * T))].push_back(fi);
    done += work[fi];
  }
  OrderForFactorisation();
}

void FactorEvaluator::OrderForFactorisation() {
  // The block graph (two blocks adjacent where a factor uses both), ordered by CHOLMOD's AMD with
  // its postorder: the fill-reducing order of H, applied to whole blocks. H is then assembled in
  // this order and factorised in its natural order, so CHOLMOD neither orders the scalar matrix
  // (EuRoC: 47,000 columns against 8,600 blocks) nor copies it into a permuted one per factorisation.
  const auto& factors = graph_->factors();
  const int B = static_cast<int>(blocks_.size());
  if (B == 0) return;
  std::vector<std::vector<int>> upper(B);  // per column block b: the blocks a <= b it meets
  for (size_t fi = 0; fi < factors.size(); ++fi) {
    const int* ids = ParamBlocks(fi);
    const size_t nb = factors[fi].blocks.size();
    for (size_t i = 0; i < nb; ++i)
      for (size_t j = 0; j < nb; ++j)
        if (ids[i] >= 0 && ids[j] >= ids[i]) upper[ids[j]].push_back(ids[i]);
  }
  std::vector<int> colptr(B + 1, 0), rowidx;
  for (int b = 0; b < B; ++b) {
    auto& r = upper[b];
    r.push_back(b);
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    rowidx.insert(rowidx.end(), r.begin(), r.end());
    colptr[b + 1] = static_cast<int>(rowidx.size());
  }
  cholmod_common cc;
  cholmod_start(&cc);
  cc.nmethods = 1;
  cc.method[0].ordering = CHOLMOD_AMD;
  cc.postorder = 1;
  cholmod_sparse A{};
  A.nrow = A.ncol = static_cast<size_t>(B);
  A.nzmax = rowidx.size();
  A.p = colptr.data();
  A.i = rowidx.data();
  A.stype = 1;
  A.itype = CHOLMOD_INT;
  A.xtype = CHOLMOD_PATTERN;
  A.dtype = CHOLMOD_DOUBLE;
  A.sorted = 1;
  A.packed = 1;
  cholmod_factor* L = cholmod_analyze(&A, &cc);
  std::vector<int> order(B);
  if (L) std::copy(static_cast<const int*>(L->Perm), static_cast<const int*>(L->Perm) + B, order.begin());
  else std::iota(order.begin(), order.end(), 0);  // (out of memory) the time order
  if (L) cholmod_free_factor(&L, &cc);
  cholmod_finish(&cc);
  std::vector<int> new_id(B);
  std::vector<Block> reordered(B);
  int offset = 0;
  for (int k = 0; k < B; ++k) {
    new_id[order[k]] = k;
    reordered[k] = blocks_[order[k]];
    reordered[k].offset = offset;
    offset += reordered[k].tangent;
  }
  blocks_ = std::move(reordered);
  for (int& id : param_block_)
    if (id >= 0) id = new_id[id];
}

FactorEvaluator::~FactorEvaluator() = default;

bool FactorEvaluator::ForEach(const Visitor& visit, std::string* error) const {
  const auto& factors = graph_->factors();
  const int T = num_parts();
  std::vector<std::string> errors(T);
  const StopCheck stop = CurrentStopCheck();  // read by every thread
  std::atomic<bool> stopped{false}, failed{false};
  auto run = [&](int t) {
    std::vector<const double*> params;
    std::vector<double*> jptr;
    std::vector<double> r, ambient, J;
    std::vector<int> block, column;
    std::vector<size_t> ambient_at;
    RowMajor P;
    size_t count = 0;
    for (size_t fi : parts_[t]) {
      if (++count % 1024 == 0 && ((stop && (stopped || stop())) || failed)) {
        if (!failed) stopped = true;
        return;
      }
      const Factor& f = factors[fi];
      const int R = f.cost->num_residuals();
      const int* ids = ParamBlocks(fi);
      const size_t nb = f.blocks.size();
      const auto& sizes = f.cost->parameter_block_sizes();
      block.clear();
      column.clear();
      ambient_at.assign(nb, 0);
      size_t ambient_size = 0;
      int cols = 0;
      for (size_t b = 0; b < nb; ++b) {
        if (ids[b] < 0) continue;
        ambient_at[b] = ambient_size;
        ambient_size += static_cast<size_t>(R) * sizes[b];
        block.push_back(ids[b]);
        column.push_back(cols);
        cols += blocks_[ids[b]].tangent;
      }
      ambient.resize(ambient_size);
      jptr.assign(nb, nullptr);
      for (size_t b = 0; b < nb; ++b)
        if (ids[b] >= 0) jptr[b] = ambient.data() + ambient_at[b];
      r.resize(R);
      params.assign(f.blocks.begin(), f.blocks.end());
      if (!f.cost->Evaluate(params.data(), r.data(), jptr.data())) {
        errors[t] = "a factor of kind '" + f.kind + "' could not be evaluated at the estimate";
        failed = true;
        return;
      }
      // The tangent Jacobian: ambient blocks, times the manifold's Plus Jacobian where there is one.
      J.resize(static_cast<size_t>(R) * cols);
      Eigen::Map<RowMajor> Jt(J.data(), R, cols);
      for (size_t b = 0, k = 0; b < nb; ++b) {
        if (ids[b] < 0) continue;
        const Block& blk = blocks_[ids[b]];
        const Eigen::Map<const RowMajor> Ja(jptr[b], R, sizes[b]);
        if (blk.manifold) {
          P.resize(sizes[b], blk.tangent);
          blk.manifold->PlusJacobian(f.blocks[b], P.data());
          Jt.middleCols(column[k], blk.tangent).noalias() = Ja * P;
        } else {
          Jt.middleCols(column[k], blk.tangent) = Ja;
        }
        ++k;
      }
      Linearized lf;
      lf.factor = fi;
      lf.rows = R;
      lf.cols = cols;
      lf.r = r.data();
      lf.J = J.data();
      lf.block = block.data();
      lf.column = column.data();
      lf.num_blocks = static_cast<int>(block.size());
      visit(t, lf);
    }
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < T; ++t) workers.emplace_back(run, t);
  if (T > 0) run(0);
  for (auto& w : workers) w.join();
  for (int t = 0; t < T; ++t)
    if (!errors[t].empty()) {
      if (error) *error = errors[t];
      return false;
    }
  if (stopped) throw Stopped("while evaluating the factors");
  return true;
}

bool FactorEvaluator::EvaluateCost(double* cost) const {
  const auto& factors = graph_->factors();
  const int T = ThreadsFor(factors.size(), num_threads_);
  std::vector<double> costs(T, 0.0);
  std::vector<char> ok(T, 1);
  ParallelRanges(factors.size(), T, [&](int t, size_t begin, size_t end) {
    std::vector<const double*> params;
    std::vector<double> r;
    for (size_t fi = begin; fi < end && ok[t]; ++fi) {
      const Factor& f = factors[fi];
      r.resize(f.cost->num_residuals());
      params.assign(f.blocks.begin(), f.blocks.end());
      if (!f.cost->Evaluate(params.data(), r.data(), nullptr)) {
        ok[t] = 0;
        return;
      }
      costs[t] += 0.5 * Eigen::Map<const Eigen::VectorXd>(r.data(), static_cast<long>(r.size())).squaredNorm();
    }
  });
  if (std::find(ok.begin(), ok.end(), 0) != ok.end()) return false;
  *cost = std::accumulate(costs.begin(), costs.end(), 0.0);
  return std::isfinite(*cost);
}

// ---------------------------------------------------------------------------------------------
// NormalEquations

struct NormalEquations::State {
  explicit State(const EstimatorGraph& graph, int num_threads) : ev(graph, num_threads) {}
  FactorEvaluator ev;
  int n = 0;

  // H's lower block triangle, assembled into the storage of its own Cholesky factor (fill
  // included), which factorises it in place: H and L are never held at once.
  std::unique_ptr<BlockCholesky> chol;
  bool holds_matrix = false;  // chol's values are H (Linearize), not L (Factorize)
  Eigen::VectorXd diagonal;   // diag(H) at the last Linearize, floored at 1e-6 (the damping's D)

  // A column block is written directly by the first part that touches it (its owner); other parts
  // that touch it add into their own buffer, summed into H after the parts are done, in part order.
  std::vector<int> owner;                           // per column block
  std::vector<std::vector<int>> foreign;            // per part: column blocks it touches but does not own
  std::vector<std::vector<size_t>> foreign_at;      // per part and foreign column: its first value in the buffer
  std::vector<std::vector<double>> foreign_values;  // per part

  Eigen::VectorXd gradient;
  double cost = 0;

  std::vector<std::vector<double>> saved;  // per block: the variable's values at SaveEstimate

  const std::vector<Block>& blocks() const { return ev.blocks(); }
};

NormalEquations::NormalEquations(const EstimatorGraph& graph, int num_threads) {
  for (const Factor& f : graph.factors())
    if (f.loss) VICAL_THROW("a factor of kind '" << f.kind << "' has a robust loss, which the normal-equations solver does not model");
  s_ = std::make_unique<State>(graph, num_threads);
  State& s = *s_;
  const FactorEvaluator& ev = s.ev;
  const auto& blocks = ev.blocks();
  const auto& factors = graph.factors();
  s.n = ev.dim();
  const int B = static_cast<int>(blocks.size());

  // The structure of H from every pair of each factor's blocks, then L's.
  {
    std::vector<std::vector<int>> rows_of(B);
    for (size_t fi = 0; fi < factors.size(); ++fi) {
      const int* ids = ev.ParamBlocks(fi);
      const size_t nb = factors[fi].blocks.size();
      for (size_t i = 0; i < nb; ++i)
        for (size_t j = 0; j < nb; ++j)
          if (ids[i] >= 0 && ids[j] > ids[i]) rows_of[ids[i]].push_back(ids[j]);
    }
    std::vector<int> sizes(B);
    for (int b = 0; b < B; ++b) sizes[b] = blocks[b].tangent;
    s.chol = std::make_unique<BlockCholesky>(std::move(sizes), rows_of);
    s.chol->set_num_threads(num_threads);
  }
  const BlockCholesky& L = *s.chol;

  const int T = ev.num_parts();
  s.owner.assign(B, -1);
  s.foreign.assign(T, {});
  std::vector<char> touched(B);
  for (int t = 0; t < T; ++t) {
    std::fill(touched.begin(), touched.end(), 0);
    for (size_t fi : ev.part(t)) {
      const int* ids = ev.ParamBlocks(fi);
      for (size_t i = 0; i < factors[fi].blocks.size(); ++i)
        if (ids[i] >= 0) touched[ids[i]] = 1;
    }
    for (int b = 0; b < B; ++b) {
      if (!touched[b]) continue;
      if (s.owner[b] < 0) s.owner[b] = t;
      else s.foreign[t].push_back(b);
    }
  }
  s.foreign_at.assign(T, {});
  s.foreign_values.assign(T, {});
  for (int t = 0; t < T; ++t) {
    size_t at = 0;
    for (int b : s.foreign[t]) {
      s.foreign_at[t].push_back(at);
      at += static_cast<size_t>(L.height(b)) * blocks[b].tangent;
    }
    s.foreign_values[t].resize(at);
  }
  s.gradient = Eigen::VectorXd::Zero(s.n);
}

NormalEquations::~NormalEquations() = default;

int NormalEquations::dim() const { return s_->n; }
const std::vector<NormalEquations::Block>& NormalEquations::blocks() const { return s_->blocks(); }
double NormalEquations::cost() const { return s_->cost; }
const Eigen::VectorXd& NormalEquations::gradient() const { return s_->gradient; }
bool NormalEquations::HoldsMatrix() const { return s_->holds_matrix; }

bool NormalEquations::Linearize(std::string* error) {
  State& s = *s_;
  VICAL_CHECK_MSG(s.chol, "Linearize after TakeFactor");
  BlockCholesky& L = *s.chol;
  const auto& blocks = s.blocks();
  const int T = s.ev.num_parts();
  s.holds_matrix = false;
  L.SetZero();
  for (auto& f : s.foreign_values) std::fill(f.begin(), f.end(), 0.0);
  std::vector<double> costs(T, 0.0);
  std::vector<Eigen::VectorXd> grads(T, Eigen::VectorXd::Zero(s.n));
  // Where each column block's values start for each part: in H, or in the part's own buffer.
  std::vector<std::vector<double*>> column(T, std::vector<double*>(blocks.size(), nullptr));
  for (int t = 0; t < T; ++t) {
    for (size_t b = 0; b < blocks.size(); ++b)
      if (s.owner[b] == t) column[t][b] = L.values() + L.PanelStart(static_cast<int>(b));
    for (size_t k = 0; k < s.foreign[t].size(); ++k)
      column[t][s.foreign[t][k]] = s.foreign_values[t].data() + s.foreign_at[t][k];
  }
  std::vector<Eigen::MatrixXd> JtJ(T);
  std::vector<Eigen::VectorXd> Jtr(T);
  const bool ok = s.ev.ForEach(
      [&](int t, const FactorEvaluator::Linearized& f) {
        const Eigen::Map<const Eigen::VectorXd> r(f.r, f.rows);
        costs[t] += 0.5 * r.squaredNorm();
        if (f.cols == 0) return;
        const Eigen::Map<const RowMajor> J(f.J, f.rows, f.cols);
        // One product per factor, then scattered into H's blocks (row block b >= column block a:
        // the lower triangle).
        Eigen::MatrixXd& M = JtJ[t];
        M.noalias() = J.transpose() * J;
        Jtr[t].noalias() = J.transpose() * r;
        for (int i = 0; i < f.num_blocks; ++i) {
          const int a = f.block[i], ta = blocks[a].tangent;
          grads[t].segment(blocks[a].offset, ta) += Jtr[t].segment(f.column[i], ta);
          for (int j = 0; j < f.num_blocks; ++j) {
            const int b = f.block[j];
            if (b < a) continue;
            Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> H_ba(column[t][a] + L.Position(b, a), blocks[b].tangent, ta,
                                                                     Eigen::OuterStride<>(L.height(a)));
            H_ba += M.block(f.column[j], f.column[i], blocks[b].tangent, ta);
          }
        }
      },
      error);
  if (!ok) return false;
  s.cost = 0;
  s.gradient.setZero(s.n);
  for (int t = 0; t < T; ++t) {
    s.cost += costs[t];
    s.gradient += grads[t];
    for (size_t k = 0; k < s.foreign[t].size(); ++k) {
      const int b = s.foreign[t][k];
      const size_t len = static_cast<size_t>(L.height(b)) * blocks[b].tangent;
      double* dst = L.values() + L.PanelStart(b);
      const double* src = s.foreign_values[t].data() + s.foreign_at[t][k];
      for (size_t i = 0; i < len; ++i) dst[i] += src[i];
    }
  }
  // The curvature of squared entries (header): d^2 C / dw^2 = (J^T J)_ii + 2 dC/dW, and
  // g_i = 2 w_i dC/dW, so 2 |dC/dW| = |g_i / w_i|.
  for (const Block& b : blocks) {
    if (!b.variable->squared || b.manifold) continue;
    for (int i = 0; i < b.tangent; ++i) {
      const double w = b.variable->data[i];
      if (w != 0) L.Diagonal(b.offset + i) += std::abs(s.gradient[b.offset + i] / w);
    }
  }
  s.diagonal.resize(s.n);
  for (int i = 0; i < s.n; ++i) s.diagonal[i] = std::max(1e-6, L.Diagonal(i));
  s.holds_matrix = true;
  return true;
}

bool NormalEquations::EvaluateCost(double* cost) const { return s_->ev.EvaluateCost(cost); }

Eigen::VectorXd NormalEquations::Damping() const { return s_->diagonal; }

bool NormalEquations::Factorize(double lambda) {
  State& s = *s_;
  VICAL_CHECK_MSG(s.holds_matrix, "Factorize without a linearisation (the last factorisation used up H)");
  BlockCholesky& L = *s.chol;
  if (lambda > 0)
    for (int i = 0; i < s.n; ++i) L.Diagonal(i) += lambda * s.diagonal[i];
  s.holds_matrix = false;  // factorised in place
  return L.Factorize();
}

Eigen::VectorXd NormalEquations::Solve(const Eigen::VectorXd& b) const {
  VICAL_CHECK_MSG(s_->chol && s_->chol->factorised(), "Solve without a factorisation");
  return s_->chol->Solve(b);
}

Eigen::MatrixXd NormalEquations::Solve(const Eigen::MatrixXd& B) const {
  VICAL_CHECK_MSG(s_->chol && s_->chol->factorised(), "Solve without a factorisation");
  return s_->chol->Solve(B);
}

Eigen::MatrixXd NormalEquations::SolveL(const Eigen::MatrixXd& B) const {
  VICAL_CHECK_MSG(s_->chol && s_->chol->factorised(), "Solve without a factorisation");
  return s_->chol->SolveL(B);
}

void NormalEquations::SaveEstimate() {
  State& s = *s_;
  s.saved.resize(s.blocks().size());
  for (size_t b = 0; b < s.blocks().size(); ++b) {
    const Variable& v = *s.blocks()[b].variable;
    s.saved[b].assign(v.data, v.data + v.size);
  }
}

void NormalEquations::ApplyStep(const Eigen::VectorXd& dx) {
  State& s = *s_;
  VICAL_CHECK(dx.size() == s.n && s.saved.size() == s.blocks().size());
  for (size_t b = 0; b < s.blocks().size(); ++b) {
    const Block& blk = s.blocks()[b];
    double* x = blk.variable->data;
    if (blk.manifold) {
      blk.manifold->Plus(s.saved[b].data(), dx.data() + blk.offset, x);
    } else {
      for (int i = 0; i < blk.tangent; ++i) x[i] = s.saved[b][i] + dx[blk.offset + i];
    }
  }
}

void NormalEquations::RestoreEstimate() {
  State& s = *s_;
  for (size_t b = 0; b < s.saved.size(); ++b) std::copy(s.saved[b].begin(), s.saved[b].end(), s.blocks()[b].variable->data);
}

double NormalEquations::SavedNorm() const {
  double sq = 0;
  for (const auto& v : s_->saved)
    for (double x : v) sq += x * x;
  return std::sqrt(sq);
}

std::unique_ptr<BlockCholesky> NormalEquations::TakeFactor() {
  VICAL_CHECK_MSG(s_->chol && s_->chol->factorised(), "TakeFactor without a factorisation");
  s_->holds_matrix = false;
  return std::move(s_->chol);
}

}  // namespace vical

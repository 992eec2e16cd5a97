#include "core/solver/normal_equations.h"

#include <algorithm>
#include <atomic>
#include <climits>
#include <numeric>
#include <thread>
#include <unordered_map>

#include "core/geometry/manifolds.h"
#include "core/solver/parallel.h"
#include "core/util/error.h"
#include "core/util/progress.h"

namespace vical {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct NormalEquations::State {
  const EstimatorGraph* graph = nullptr;
  int num_threads = 1;
  std::vector<Block> blocks;
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds;
  std::unordered_map<const double*, int> block_of;
  int n = 0;

  // Per factor: the H block of each of its parameter blocks (-1: not free), flattened.
  std::vector<size_t> first_param;  // per factor, into param_block; first_param[f + 1] ends it
  std::vector<int> param_block;

  // H's upper block triangle. Column block b holds the row blocks rows_of[b] (sorted, all <= b),
  // row block rows_of[b][k] starting at row_offset[b][k] within each of its columns; each column
  // of block b has height[b] values, its first at colptr[offset(b) + c].
  std::vector<std::vector<int>> rows_of, row_offset;
  std::vector<int> height;
  std::vector<int> colptr, rowidx;
  std::vector<double> values;
  std::vector<size_t> diag_pos;  // per coordinate: where H_ii is in `values`

  // Threads: each evaluates a contiguous part (in time order) of the factors. A column block is
  // written directly by the first part that touches it (its owner); other parts that touch it add
  // into their own buffer, summed into H after the parts are done, in part order.
  std::vector<std::vector<size_t>> part_factors;
  std::vector<int> owner;                             // per column block
  std::vector<std::vector<int>> foreign;              // per part: column blocks it touches but does not own
  std::vector<std::vector<size_t>> foreign_at;        // per part and foreign column: its first value in the buffer
  std::vector<std::vector<double>> foreign_values;    // per part

  Eigen::VectorXd gradient;
  double cost = 0;
  bool linearized = false;

  std::unique_ptr<InformationFactor::Impl> factor;  // CHOLMOD workspace and L
  bool analysed = false, factorised = false;

  std::vector<std::vector<double>> saved;  // per block: the variable's values at SaveEstimate

  size_t nnz() const { return rowidx.size(); }
  int Position(int a, int b) const {  // of row block a within column block b
    const auto& r = rows_of[b];
    return row_offset[b][std::lower_bound(r.begin(), r.end(), a) - r.begin()];
  }
  cholmod_sparse View() {
    cholmod_sparse A{};
    A.nrow = A.ncol = static_cast<size_t>(n);
    A.nzmax = values.size();
    A.p = colptr.data();
    A.i = rowidx.data();
    A.x = values.data();
    A.stype = 1;  // symmetric, upper triangle stored (the lower half of diagonal blocks is ignored)
    A.itype = CHOLMOD_INT;
    A.xtype = CHOLMOD_REAL;
    A.dtype = CHOLMOD_DOUBLE;
    A.sorted = 1;
    A.packed = 1;
    return A;
  }
};

NormalEquations::NormalEquations(const EstimatorGraph& graph, int num_threads) : s_(std::make_unique<State>()) {
  State& s = *s_;
  s.graph = &graph;
  s.num_threads = std::max(1, num_threads);
  const auto& vars = graph.variables();
  const auto& factors = graph.factors();
  for (const Factor& f : factors)
    if (f.loss) VICAL_THROW("a factor of kind '" << f.kind << "' has a robust loss, which the normal-equations solver does not model");

  // Free variables in time order (knots by the centre of their support, calibration parameters
  // last), so that H is banded apart from its last rows and columns.
  std::vector<size_t> order;
  for (size_t i = 0; i < vars.size(); ++i)
    if (graph.IsFree(vars[i])) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return vars[a].order_key < vars[b].order_key; });
  for (size_t i : order) {
    const Variable& v = vars[i];
    Block b;
    b.variable = &v;
    b.offset = s.n;
    b.tangent = v.tangent_size();
    if (v.manifold == ManifoldKind::kRotation) s.manifolds.push_back(MakeRotationManifold());
    else if (v.manifold == ManifoldKind::kFixedNorm) s.manifolds.push_back(MakeFixedNormManifold());
    if (v.manifold != ManifoldKind::kEuclidean) b.manifold = s.manifolds.back().get();
    s.block_of[v.data] = static_cast<int>(s.blocks.size());
    s.blocks.push_back(b);
    s.n += b.tangent;
  }
  const int B = static_cast<int>(s.blocks.size());

  // Per factor its blocks; the structure of H from every pair of them.
  s.first_param.reserve(factors.size() + 1);
  s.rows_of.resize(B);
  std::vector<int> first_block(factors.size(), B);  // the lowest block a factor touches: its place in time
  for (size_t fi = 0; fi < factors.size(); ++fi) {
    s.first_param.push_back(s.param_block.size());
    const size_t begin = s.param_block.size();
    for (double* p : factors[fi].blocks) {
      const auto it = s.block_of.find(p);
      s.param_block.push_back(it == s.block_of.end() ? -1 : it->second);
    }
    for (size_t i = begin; i < s.param_block.size(); ++i) {
      const int a = s.param_block[i];
      if (a < 0) continue;
      first_block[fi] = std::min(first_block[fi], a);
      for (size_t j = begin; j < s.param_block.size(); ++j) {
        const int b = s.param_block[j];
        if (b >= a) s.rows_of[b].push_back(a);
      }
    }
  }
  s.first_param.push_back(s.param_block.size());
  s.row_offset.resize(B);
  s.height.resize(B);
  size_t nnz = 0;
  for (int b = 0; b < B; ++b) {
    auto& r = s.rows_of[b];
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    int off = 0;
    for (int a : r) {
      s.row_offset[b].push_back(off);
      off += s.blocks[a].tangent;
    }
    s.height[b] = off;
    nnz += static_cast<size_t>(off) * s.blocks[b].tangent;
  }
  if (nnz > static_cast<size_t>(INT_MAX))
    VICAL_THROW("the information matrix has " << nnz << " nonzeros, more than CHOLMOD's 32-bit indices address");
  s.colptr.assign(s.n + 1, 0);
  s.rowidx.resize(nnz);
  s.diag_pos.resize(s.n);
  for (int b = 0; b < B; ++b) {
    const Block& blk = s.blocks[b];
    for (int c = 0; c < blk.tangent; ++c) {
      const int col = blk.offset + c;
      s.colptr[col + 1] = s.colptr[col] + s.height[b];
      int* out = &s.rowidx[s.colptr[col]];
      for (int a : s.rows_of[b])
        for (int r = 0; r < s.blocks[a].tangent; ++r) *out++ = s.blocks[a].offset + r;
      s.diag_pos[col] = static_cast<size_t>(s.colptr[col]) + s.Position(b, b) + c;
    }
  }

  // Parts: every factor (those that touch no free variable count in the cost only) in time order (by the lowest block they touch), cut where each part has about
  // the same work (residuals x coordinates^2, the J^T J products).
  std::vector<size_t> by_time(factors.size());
  std::iota(by_time.begin(), by_time.end(), 0);
  std::stable_sort(by_time.begin(), by_time.end(), [&](size_t a, size_t b) { return first_block[a] < first_block[b]; });
  std::vector<double> work(factors.size());
  double total = 0;
  for (size_t fi = 0; fi < factors.size(); ++fi) {
    int t = 0;
    for (size_t i = s.first_param[fi]; i < s.first_param[fi + 1]; ++i)
      if (s.param_block[i] >= 0) t += s.blocks[s.param_block[i]].tangent;
    work[fi] = static_cast<double>(factors[fi].cost->num_residuals()) * (1.0 + t) * (1.0 + t);
    total += work[fi];
  }
  const int T = ThreadsFor(factors.size(), s.num_threads);
  s.part_factors.assign(T, {});
  double done = 0;
  for (size_t fi : by_time) {
    const int part = std::min(T - 1, static_cast<int>(done / total * T));
    s.part_factors[part].push_back(fi);
    done += work[fi];
  }
  s.owner.assign(B, -1);
  s.foreign.assign(T, {});
  std::vector<char> touched(B);
  for (int t = 0; t < T; ++t) {
    std::fill(touched.begin(), touched.end(), 0);
    for (size_t fi : s.part_factors[t])
      for (size_t i = s.first_param[fi]; i < s.first_param[fi + 1]; ++i)
        if (s.param_block[i] >= 0) touched[s.param_block[i]] = 1;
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
      at += static_cast<size_t>(s.height[b]) * s.blocks[b].tangent;
    }
    s.foreign_values[t].resize(at);
  }
  s.gradient = Eigen::VectorXd::Zero(s.n);
  s.factor = std::make_unique<InformationFactor::Impl>();
  s.factor->cc.nmethods = 1;
  s.factor->cc.method[0].ordering = CHOLMOD_AMD;  // less fill than the time order (EuRoC: 4.2M against 7.7M)
}

NormalEquations::~NormalEquations() = default;

int NormalEquations::dim() const { return s_->n; }
const std::vector<NormalEquations::Block>& NormalEquations::blocks() const { return s_->blocks; }
int NormalEquations::BlockOf(const double* data) const {
  const auto it = s_->block_of.find(data);
  return it == s_->block_of.end() ? -1 : it->second;
}
double NormalEquations::cost() const { return s_->cost; }
const Eigen::VectorXd& NormalEquations::gradient() const { return s_->gradient; }

bool NormalEquations::Linearize(std::string* error) {
  State& s = *s_;
  const auto& factors = s.graph->factors();
  const int T = static_cast<int>(s.part_factors.size());
  s.values.assign(s.nnz(), 0.0);
  for (auto& f : s.foreign_values) std::fill(f.begin(), f.end(), 0.0);
  std::vector<double> costs(T, 0.0);
  std::vector<Eigen::VectorXd> grads(T);
  std::vector<std::string> errors(T);
  const StopCheck stop = CurrentStopCheck();  // read by every thread
  std::atomic<bool> stopped{false};
  auto run = [&](int t) {
    // Where each column block's values start for this part: in H, or in its own buffer.
    std::vector<double*> column(s.blocks.size(), nullptr);
    for (size_t b = 0; b < s.blocks.size(); ++b)
      if (s.owner[b] == t) column[b] = s.values.data() + s.colptr[s.blocks[b].offset];
    for (size_t k = 0; k < s.foreign[t].size(); ++k) column[s.foreign[t][k]] = s.foreign_values[t].data() + s.foreign_at[t][k];
    Eigen::VectorXd& g = grads[t];
    g.setZero(s.n);
    std::vector<const double*> params;
    std::vector<double*> jptr;
    std::vector<double> r, ambient, tangent;
    std::vector<size_t> at;  // per parameter: its tangent Jacobian in `tangent`
    RowMajor P;
    size_t count = 0;
    for (size_t fi : s.part_factors[t]) {
      if (++count % 1024 == 0 && stop && (stopped || stop())) {
        stopped = true;
        return;
      }
      const Factor& f = factors[fi];
      const int R = f.cost->num_residuals();
      const size_t p0 = s.first_param[fi], nb = s.first_param[fi + 1] - p0;
      const auto& sizes = f.cost->parameter_block_sizes();
      size_t ambient_size = 0, tangent_size = 0;
      for (size_t b = 0; b < nb; ++b) {
        const int id = s.param_block[p0 + b];
        if (id < 0) continue;
        ambient_size += static_cast<size_t>(R) * sizes[b];
        tangent_size += static_cast<size_t>(R) * s.blocks[id].tangent;
      }
      ambient.resize(ambient_size);
      tangent.resize(tangent_size);
      jptr.assign(nb, nullptr);
      at.assign(nb, 0);
      for (size_t b = 0, a = 0, tg = 0; b < nb; ++b) {
        const int id = s.param_block[p0 + b];
        if (id < 0) continue;
        jptr[b] = ambient.data() + a;
        at[b] = tg;
        a += static_cast<size_t>(R) * sizes[b];
        tg += static_cast<size_t>(R) * s.blocks[id].tangent;
      }
      r.resize(R);
      params.assign(f.blocks.begin(), f.blocks.end());
      if (!f.cost->Evaluate(params.data(), r.data(), jptr.data())) {
        errors[t] = "a factor of kind '" + f.kind + "' could not be evaluated at the estimate";
        return;
      }
      const Eigen::Map<const Eigen::VectorXd> rv(r.data(), R);
      costs[t] += 0.5 * rv.squaredNorm();
      for (size_t b = 0; b < nb; ++b) {
        const int id = s.param_block[p0 + b];
        if (id < 0) continue;
        const Block& blk = s.blocks[id];
        Eigen::Map<RowMajor> J(tangent.data() + at[b], R, blk.tangent);
        const Eigen::Map<const RowMajor> Ja(jptr[b], R, sizes[b]);
        if (blk.manifold) {
          P.resize(sizes[b], blk.tangent);
          blk.manifold->PlusJacobian(f.blocks[b], P.data());
          J.noalias() = Ja * P;
        } else {
          J = Ja;
        }
        g.segment(blk.offset, blk.tangent).noalias() += J.transpose() * rv;
      }
      for (size_t i = 0; i < nb; ++i) {
        const int a = s.param_block[p0 + i];
        if (a < 0) continue;
        const Eigen::Map<const RowMajor> Ja(tangent.data() + at[i], R, s.blocks[a].tangent);
        for (size_t j = 0; j < nb; ++j) {
          const int b = s.param_block[p0 + j];
          if (b < a) continue;
          const Eigen::Map<const RowMajor> Jb(tangent.data() + at[j], R, s.blocks[b].tangent);
          Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> H_ab(column[b] + s.Position(a, b), s.blocks[a].tangent,
                                                                   s.blocks[b].tangent, Eigen::OuterStride<>(s.height[b]));
          H_ab.noalias() += Ja.transpose() * Jb;
        }
      }
    }
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < T; ++t) workers.emplace_back(run, t);
  if (T > 0) run(0);
  for (auto& w : workers) w.join();
  if (stopped) throw Stopped("while forming the normal equations");
  s.linearized = false;
  for (int t = 0; t < T; ++t)
    if (!errors[t].empty()) {
      if (error) *error = errors[t];
      return false;
    }
  s.cost = 0;
  s.gradient.setZero(s.n);
  for (int t = 0; t < T; ++t) {
    s.cost += costs[t];
    s.gradient += grads[t];
    for (size_t k = 0; k < s.foreign[t].size(); ++k) {
      const int b = s.foreign[t][k];
      const size_t len = static_cast<size_t>(s.height[b]) * s.blocks[b].tangent;
      double* dst = s.values.data() + s.colptr[s.blocks[b].offset];
      const double* src = s.foreign_values[t].data() + s.foreign_at[t][k];
      for (size_t i = 0; i < len; ++i) dst[i] += src[i];
    }
  }
  s.linearized = true;
  return true;
}

bool NormalEquations::EvaluateCost(double* cost) const {
  const auto& factors = s_->graph->factors();
  const int T = ThreadsFor(factors.size(), s_->num_threads);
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

Eigen::VectorXd NormalEquations::Damping() const {
  const State& s = *s_;
  VICAL_CHECK(s.values.size() == s.nnz());
  Eigen::VectorXd d(s.n);
  for (int i = 0; i < s.n; ++i) d[i] = std::max(1e-6, s.values[s.diag_pos[i]]);
  return d;
}

bool NormalEquations::Factorize(double lambda) {
  State& s = *s_;
  VICAL_CHECK_MSG(s.linearized && s.values.size() == s.nnz() && s.factor, "Factorize without a linearisation");
  cholmod_common& cc = s.factor->cc;
  cholmod_sparse A = s.View();
  cholmod_factor*& L = s.factor->L;
  if (!s.analysed) {
    L = cholmod_analyze(&A, &cc);
    VICAL_CHECK_MSG(L, "CHOLMOD's analysis of the information matrix failed");
    s.analysed = true;
    ThrowIfStopRequested("while factorising the normal equations");
  }
  std::vector<double> diagonal;
  if (lambda > 0) {
    diagonal.resize(s.n);
    for (int i = 0; i < s.n; ++i) {
      double& h = s.values[s.diag_pos[i]];
      diagonal[i] = h;
      h += lambda * std::max(1e-6, h);
    }
  }
  const bool ok = cholmod_factorize(&A, L, &cc) && L->minor == static_cast<size_t>(s.n);
  for (size_t i = 0; i < diagonal.size(); ++i) s.values[s.diag_pos[i]] = diagonal[i];
  s.factorised = ok;
  s.factor->n = s.n;
  return ok;
}

Eigen::VectorXd NormalEquations::Solve(const Eigen::VectorXd& b) const {
  VICAL_CHECK_MSG(s_->factorised, "Solve without a factorisation");
  return s_->factor->Solve(b);
}

Eigen::MatrixXd NormalEquations::Solve(const Eigen::MatrixXd& B) const {
  VICAL_CHECK_MSG(s_->factorised, "Solve without a factorisation");
  Eigen::MatrixXd copy = B;
  cholmod_common& cc = s_->factor->cc;
  cholmod_dense Bd = Eigen::viewAsCholmod(copy);
  cholmod_dense* Xd = cholmod_solve(CHOLMOD_A, s_->factor->L, &Bd, &cc);
  VICAL_CHECK_MSG(Xd, "CHOLMOD solve failed");
  Eigen::MatrixXd X = Eigen::Map<const Eigen::MatrixXd>(static_cast<const double*>(Xd->x), B.rows(), B.cols());
  cholmod_free_dense(&Xd, &cc);
  return X;
}

void NormalEquations::SaveEstimate() {
  State& s = *s_;
  s.saved.resize(s.blocks.size());
  for (size_t b = 0; b < s.blocks.size(); ++b) {
    const Variable& v = *s.blocks[b].variable;
    s.saved[b].assign(v.data, v.data + v.size);
  }
}

void NormalEquations::ApplyStep(const Eigen::VectorXd& dx) {
  State& s = *s_;
  VICAL_CHECK(dx.size() == s.n && s.saved.size() == s.blocks.size());
  for (size_t b = 0; b < s.blocks.size(); ++b) {
    const Block& blk = s.blocks[b];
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
  for (size_t b = 0; b < s.saved.size(); ++b) std::copy(s.saved[b].begin(), s.saved[b].end(), s.blocks[b].variable->data);
}

double NormalEquations::SavedNorm() const {
  double sq = 0;
  for (const auto& v : s_->saved)
    for (double x : v) sq += x * x;
  return std::sqrt(sq);
}

void NormalEquations::ReleaseMatrix() {
  s_->values = std::vector<double>();
  s_->linearized = false;
}

std::unique_ptr<InformationFactor::Impl> NormalEquations::TakeFactor() {
  s_->factorised = false;
  s_->analysed = false;
  return std::move(s_->factor);
}

size_t NormalEquations::MatrixBytes() const {
  const State& s = *s_;
  size_t bytes = s.values.capacity() * sizeof(double) + s.rowidx.capacity() * sizeof(int) + s.colptr.capacity() * sizeof(int);
  for (const auto& f : s.foreign_values) bytes += f.capacity() * sizeof(double);
  return bytes;
}

size_t NormalEquations::FactorBytes() const {
  const State& s = *s_;
  if (!s.factor || !s.factor->L) return 0;
  const cholmod_factor* L = s.factor->L;
  return L->is_super ? L->xsize * sizeof(double) + L->ssize * sizeof(int) : L->nzmax * (sizeof(double) + sizeof(int));
}

}  // namespace vical

#include "core/solver/fixed_information.h"

#include <Eigen/Eigenvalues>
#include <random>

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <set>
#include <thread>
#include <unordered_map>

#include "core/geometry/manifolds.h"
#include "core/solver/information_factor_impl.h"
#include "core/solver/normal_equations.h"
#include "core/solver/parallel.h"
#include "core/util/error.h"

namespace vical {

void FixedInformationOptions::Check() const {
  if (max_iterations < 1) VICAL_THROW("fixed-information solver: max_iterations must be at least 1");
  if (!(function_tolerance > 0)) VICAL_THROW("fixed-information solver: function_tolerance must be positive");
  if (!(inner_tolerance > 0 && inner_tolerance < 1)) VICAL_THROW("fixed-information solver: inner_tolerance must be in (0, 1)");
  if (num_threads < 1) VICAL_THROW("fixed-information solver: num_threads must be at least 1");
}

FixedInformationOptions FixedInformationOptions::From(const SolverOptions& solver) {
  FixedInformationOptions o;
  o.max_iterations = solver.max_iterations;
  o.function_tolerance = solver.function_tolerance;
  o.num_threads = solver.num_threads;
  return o;
}

namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// A free variable of the graph and where its tangent coordinates are in the factor's vector.
struct FreeSlot {
  std::string name;
  double* data = nullptr;
  int size = 0, tangent = 0, offset = 0;
  const ceres::Manifold* manifold = nullptr;  // null: Euclidean
  bool held = false;                          // linearised (its gradient is kept) but not moved
};

// Where each factor's Jacobian blocks with respect to the slots live in one flat buffer: per
// factor its blocks, each residuals x tangent, row-major.
struct JacobianLayout {
  struct Entry {
    int block = 0;  // parameter block index in the factor
    const FreeSlot* slot = nullptr;
    size_t at = 0;  // first value in the buffer
  };
  std::vector<size_t> first;  // per factor: its first entry; first[f + 1] ends it
  std::vector<Entry> entries;
  std::vector<int> rows;  // residuals per factor
  std::vector<size_t> first_row;  // per factor: its first residual in Linearization::r
  size_t values = 0, total_rows = 0;

  JacobianLayout(const EstimatorGraph& graph, const std::unordered_map<const double*, const FreeSlot*>& slot_of) {
    for (const Factor& f : graph.factors()) {
      first.push_back(entries.size());
      const int R = f.cost->num_residuals();
      rows.push_back(R);
      first_row.push_back(total_rows);
      total_rows += R;
      for (size_t b = 0; b < f.blocks.size(); ++b) {
        const auto it = slot_of.find(f.blocks[b]);
        if (it == slot_of.end()) continue;
        entries.push_back({static_cast<int>(b), it->second, values});
        values += static_cast<size_t>(R) * it->second->tangent;
      }
    }
    first.push_back(entries.size());
  }
};

// Linearises every factor at the current estimate; per-thread sums are added in a fixed order.
// With `keep_residuals` the residuals are kept too (lin->r). False if a factor cannot be evaluated
// (e.g. a time offset outside its padded interval).
bool Linearize(const EstimatorGraph& graph, const JacobianLayout& layout, int n, int num_threads, Linearization* lin,
               bool keep_residuals = false) {
  const auto& factors = graph.factors();
  const int T = ThreadsFor(factors.size(), num_threads);
  if (lin->J.capacity() < layout.values) lin->J.reserve(layout.values + layout.values / 4);  // room for larger models
  lin->J.resize(layout.values);
  lin->r.resize(keep_residuals ? layout.total_rows : 0);
  std::vector<double> costs(T, 0.0);
  std::vector<Eigen::VectorXd> grads(T, Eigen::VectorXd::Zero(n));
  std::vector<char> ok(T, 1);
  ParallelRanges(factors.size(), T, [&](int t, size_t begin, size_t end) {
    std::vector<double*> jptr;
    std::vector<const double*> params;
    std::vector<double> r, ambient;
    RowMajor P;
    for (size_t fi = begin; fi < end && ok[t]; ++fi) {
      const Factor& f = factors[fi];
      const int R = layout.rows[fi];
      jptr.assign(f.blocks.size(), nullptr);
      // Euclidean blocks are written in place; manifold blocks through `ambient`, then times the
      // manifold's Plus Jacobian.
      size_t ambient_size = 0;
      for (size_t e = layout.first[fi]; e < layout.first[fi + 1]; ++e)
        if (layout.entries[e].slot->manifold) ambient_size += static_cast<size_t>(R) * layout.entries[e].slot->size;
      ambient.resize(ambient_size);
      size_t a = 0;
      for (size_t e = layout.first[fi]; e < layout.first[fi + 1]; ++e) {
        const auto& en = layout.entries[e];
        if (en.slot->manifold) {
          jptr[en.block] = ambient.data() + a;
          a += static_cast<size_t>(R) * en.slot->size;
        } else {
          jptr[en.block] = lin->J.data() + en.at;
        }
      }
      r.resize(R);
      params.assign(f.blocks.begin(), f.blocks.end());
      if (!f.cost->Evaluate(params.data(), r.data(), jptr.data())) {
        ok[t] = 0;
        break;
      }
      const Eigen::Map<const Eigen::VectorXd> rv(r.data(), R);
      if (keep_residuals) std::copy(r.begin(), r.end(), lin->r.begin() + layout.first_row[fi]);
      costs[t] += 0.5 * rv.squaredNorm();
      for (size_t e = layout.first[fi]; e < layout.first[fi + 1]; ++e) {
        const auto& en = layout.entries[e];
        const FreeSlot& s = *en.slot;
        Eigen::Map<RowMajor> J(lin->J.data() + en.at, R, s.tangent);
        if (s.manifold) {
          P.resize(s.size, s.tangent);
          s.manifold->PlusJacobian(s.data, P.data());
          J.noalias() = Eigen::Map<const RowMajor>(jptr[en.block], R, s.size) * P;
        }
        grads[t].segment(s.offset, s.tangent).noalias() += J.transpose() * rv;
      }
    }
  });
  if (std::find(ok.begin(), ok.end(), 0) != ok.end()) return false;
  lin->cost = 0;
  lin->gradient.setZero(n);
  for (int t = 0; t < T; ++t) {
    lin->cost += costs[t];
    lin->gradient += grads[t];
  }
  return true;
}

// J^T J v for the kept Jacobians.
Eigen::VectorXd InformationTimes(const JacobianLayout& layout, const Linearization& lin, const Eigen::VectorXd& v,
                                 int num_threads) {
  const size_t F = layout.rows.size();
  const int T = ThreadsFor(F, num_threads);
  std::vector<Eigen::VectorXd> out(T, Eigen::VectorXd::Zero(v.size()));
  ParallelRanges(F, T, [&](int t, size_t begin, size_t end) {
    Eigen::VectorXd Jv;
    for (size_t fi = begin; fi < end; ++fi) {
      if (layout.first[fi] == layout.first[fi + 1]) continue;
      const int R = layout.rows[fi];
      Jv.setZero(R);
      for (size_t e = layout.first[fi]; e < layout.first[fi + 1]; ++e) {
        const auto& en = layout.entries[e];
        Jv.noalias() += Eigen::Map<const RowMajor>(lin.J.data() + en.at, R, en.slot->tangent) *
                        v.segment(en.slot->offset, en.slot->tangent);
      }
      for (size_t e = layout.first[fi]; e < layout.first[fi + 1]; ++e) {
        const auto& en = layout.entries[e];
        out[t].segment(en.slot->offset, en.slot->tangent).noalias() +=
            Eigen::Map<const RowMajor>(lin.J.data() + en.at, R, en.slot->tangent).transpose() * Jv;
      }
    }
  });
  for (int t = 1; t < T; ++t) out[0] += out[t];
  return std::move(out[0]);
}

// The graph's free variables that some factor uses (Ceres' reduced problem counts these), as slots
// in the factor's coordinates. Empty `message` on success.
std::vector<FreeSlot> MakeSlots(const EstimatorGraph& graph, const InformationFactor::Impl& F,
                                const std::set<std::string>& held, const ceres::Manifold* rotation,
                                const ceres::Manifold* fixed_norm, std::string* message) {
  std::set<const double*> used;
  for (const Factor& f : graph.factors()) {
    if (f.loss) {
      *message = "a factor of kind '" + f.kind + "' has a robust loss, which this solver does not model";
      return {};
    }
    used.insert(f.blocks.begin(), f.blocks.end());
  }
  std::vector<FreeSlot> slots;
  for (const Variable& v : graph.variables()) {
    if (!graph.IsFree(v) || !used.count(v.data)) continue;
    const auto it = F.blocks.find(v.name);
    if (it == F.blocks.end() || it->second.size != v.size || it->second.manifold != v.manifold) {
      *message = "variable '" + v.name + "' is not in the information factor (or has another size or manifold)";
      return {};
    }
    FreeSlot s;
    s.name = v.name;
    s.data = v.data;
    s.size = v.size;
    s.tangent = v.tangent_size();
    s.offset = it->second.offset;
    s.manifold = v.manifold == ManifoldKind::kRotation ? rotation : v.manifold == ManifoldKind::kFixedNorm ? fixed_norm : nullptr;
    s.held = held.count(v.name) > 0;
    slots.push_back(std::move(s));
  }
  return slots;
}

// Solves with H0_AA, A = the factor's variables other than the held ones R, from the factor of the
// whole H0: (H0_AA)^-1 b = [H0^-1 b]_A - (H0^-1)_AR ((H0^-1)_RR)^-1 [H0^-1 b]_R for b zero on R; the
// columns (H0^-1)_.R are the kept calibration columns, so R must be calibration variables.
class SubsetSolver {
 public:
  SubsetSolver(const InformationFactor::Impl& F, const std::vector<std::string>& held) : F_(F) {
    for (const std::string& name : held) {
      const auto it = F.blocks.find(name);
      if (it == F.blocks.end() || it->second.calibration_column < 0) {
        error_ = "variable '" + name + "' of the information factor is held but is not a calibration variable";
        return;
      }
      for (int i = 0; i < it->second.tangent; ++i) {
        rows_.push_back(it->second.offset + i);
        cols_.push_back(it->second.calibration_column + i);
      }
    }
    const int r = static_cast<int>(rows_.size());
    X_R_.resize(F.n, r);
    Eigen::MatrixXd C_RR(r, r);
    const Eigen::MatrixXd& X = F.CalibrationColumns();
    for (int j = 0; j < r; ++j) X_R_.col(j) = X.col(cols_[j]);
    for (int i = 0; i < r; ++i) C_RR.row(i) = X_R_.row(rows_[i]);
    C_RR_.compute(C_RR);
  }
  const std::string& error() const { return error_; }
  // Sets b to zero on R.
  void ZeroHeld(Eigen::VectorXd* b) const {
    for (int i : rows_) (*b)[i] = 0.0;
  }
  Eigen::VectorXd Solve(const Eigen::VectorXd& b) const {
    Eigen::VectorXd x = F_.Solve(b);
    if (!rows_.empty()) {
      Eigen::VectorXd x_R(rows_.size());
      for (size_t i = 0; i < rows_.size(); ++i) x_R[i] = x[rows_[i]];
      x.noalias() -= X_R_ * C_RR_.solve(x_R);
      ZeroHeld(&x);
    }
    return x;
  }
  // B^T (H_SS)^-1 B (B's rows on R taken as zero) by the forward substitution alone:
  // B^T H^-1 B = Z^T Z with Z = L^-1 B, less the held part (X_R^T B)^T C_RR^-1 (X_R^T B).
  Eigen::MatrixXd Gram(Eigen::MatrixXd B) const {
    for (int i : rows_) B.row(i).setZero();
    const Eigen::MatrixXd Z = F_.SolveLower(B);
    Eigen::MatrixXd G = Z.transpose() * Z;
    if (!rows_.empty()) {
      const Eigen::MatrixXd W = X_R_.transpose() * B;
      G.noalias() -= W.transpose() * C_RR_.solve(W);
    }
    return G;
  }

 private:
  const InformationFactor::Impl& F_;
  std::vector<int> rows_, cols_;  // R's coordinates in H0 and its columns in X
  Eigen::MatrixXd X_R_;
  Eigen::LDLT<Eigen::MatrixXd> C_RR_;
  std::string error_;
};

}  // namespace

SolverSummary SolveWithFixedInformation(EstimatorGraph* graph, const InformationFactor& factor,
                                        const std::vector<std::string>& held_names,
                                        const FixedInformationOptions& options) {
  options.Check();
  const auto t0 = std::chrono::steady_clock::now();
  const InformationFactor::Impl& F = factor.impl();
  SolverSummary out;
  out.linear_solver = "Gauss-Newton, conjugate gradients preconditioned with a kept factorisation";
  out.termination = "FAILURE";
  auto finish = [&]() {
    out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
  };
  const auto rotation = MakeRotationManifold();
  const auto fixed_norm = MakeFixedNormManifold();
  const std::set<std::string> held(held_names.begin(), held_names.end());
  const std::vector<FreeSlot> slots = MakeSlots(*graph, F, held, rotation.get(), fixed_norm.get(), &out.message);
  if (!out.message.empty()) return finish();
  std::unordered_map<const double*, const FreeSlot*> slot_of;
  std::set<std::string> moving;
  for (const FreeSlot& s : slots) {
    slot_of[s.data] = &s;
    if (s.held) continue;
    moving.insert(s.name);
    out.num_parameters += s.tangent;
  }
  for (const Factor& f : graph->factors())
    if (std::any_of(f.blocks.begin(), f.blocks.end(), [&](double* p) {
          const auto it = slot_of.find(p);
          return it != slot_of.end() && !it->second->held;
        }))
      out.num_residuals += f.cost->num_residuals();

  // R: the factor's variables that do not move.
  std::vector<std::string> not_moving;
  for (const auto& [name, b] : F.blocks)
    if (!moving.count(name)) not_moving.push_back(name);
  const SubsetSolver precondition(F, not_moving);  // (H0_SS)^-1
  if (!precondition.error().empty()) {
    out.message = precondition.error();
    return finish();
  }
  const JacobianLayout layout(*graph, slot_of);
  const int n = F.n;
  double evaluator_s = 0, solver_s = 0;
  int cg_iterations = 0;
  // The Gauss-Newton step: H_SS dx = -g_S by preconditioned conjugate gradients.
  auto gauss_newton_step = [&](const Linearization& lin) {
    const auto ts = std::chrono::steady_clock::now();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n), res = -lin.gradient;
    precondition.ZeroHeld(&res);
    Eigen::VectorXd z = precondition.Solve(res), p = z;
    double rz = res.dot(z);
    const double rz0 = rz;
    for (int k = 0; k < 100 && rz > options.inner_tolerance * rz0; ++k) {
      Eigen::VectorXd Hp = InformationTimes(layout, lin, p, options.num_threads);
      precondition.ZeroHeld(&Hp);
      const double pHp = p.dot(Hp);
      if (!(pHp > 0)) break;
      const double alpha = rz / pHp;
      x.noalias() += alpha * p;
      res.noalias() -= alpha * Hp;
      z = precondition.Solve(res);
      const double rz_next = res.dot(z);
      p = z + (rz_next / rz) * p;
      rz = rz_next;
      ++cg_iterations;
    }
    solver_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
    return x;
  };
  auto linearize = [&](Linearization* lin) {
    const auto t = std::chrono::steady_clock::now();
    // Residuals kept too: SplitScoreTests at the refit's estimate reuses this linearisation.
    const bool ok = Linearize(*graph, layout, n, options.num_threads, lin, /*keep_residuals=*/true);
    evaluator_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
    return ok;
  };

  // Start from the kept linearisation if it is of this graph at this estimate.
  Linearization lin, next;
  const bool reuse = F.kept.graph == graph && F.kept.lin.J.size() == layout.values && F.kept.values == EstimateKey(*graph);
  lin = std::move(F.kept.lin);
  next.J.swap(F.kept.spare);
  F.kept.graph = nullptr;
  if (!reuse && !linearize(&lin)) {
    out.message = "the cost could not be evaluated at the starting estimate";
    F.kept.lin = std::move(lin);
    F.kept.spare.swap(next.J);
    return finish();
  }
  out.initial_cost = out.final_cost = lin.cost;
  std::vector<std::vector<double>> saved(slots.size());
  std::vector<double> moved;
  for (int it = 0;; ++it) {
    // The kept linearisation is of no use to a run that unwinds.
    ThrowIfStopRequested("during a Gauss-Newton refit (iteration " + std::to_string(it) + ")");
    const Eigen::VectorXd dx = gauss_newton_step(lin);
    const double predicted = -0.5 * lin.gradient.dot(dx);  // the Gauss-Newton model's decrease
    if (predicted <= options.function_tolerance * lin.cost) {
      out.converged = true;
      out.termination = "CONVERGENCE";
      char buf[160];
      std::snprintf(buf, sizeof buf, "predicted decrease %.3g <= %.3g x cost", predicted, options.function_tolerance);
      out.message = buf;
      break;
    }
    if (it == options.max_iterations) {
      out.termination = "NO_CONVERGENCE";
      out.message = "maximum number of iterations reached";
      break;
    }
    for (size_t k = 0; k < slots.size(); ++k) saved[k].assign(slots[k].data, slots[k].data + slots[k].size);
    bool accepted = false;
    double scale = 1.0;
    for (int halving = 0; halving <= 4 && !accepted; ++halving, scale *= 0.5) {
      for (size_t k = 0; k < slots.size(); ++k) {
        const FreeSlot& s = slots[k];
        if (s.held) continue;
        const Eigen::VectorXd d = scale * dx.segment(s.offset, s.tangent);
        if (s.manifold) {
          moved.resize(s.size);
          s.manifold->Plus(saved[k].data(), d.data(), moved.data());
          std::copy(moved.begin(), moved.end(), s.data);
        } else {
          for (int i = 0; i < s.size; ++i) s.data[i] = saved[k][i] + d[i];
        }
      }
      if (linearize(&next) && next.cost < lin.cost) {
        accepted = true;
        std::swap(lin, next);
      } else {
        for (size_t k = 0; k < slots.size(); ++k) std::copy(saved[k].begin(), saved[k].end(), slots[k].data);
      }
    }
    if (!accepted) {
      out.termination = "NO_CONVERGENCE";
      out.message = "no step along the Gauss-Newton direction lowered the cost";
      break;
    }
    ++out.iterations;
    out.final_cost = lin.cost;
    if (options.iteration) options.iteration({"fixed-information", out.iterations, lin.cost});
  }
  out.message += " (" + std::to_string(cg_iterations) + " conjugate-gradient iterations)";
  out.evaluator_s = evaluator_s;
  out.linear_solver_s = solver_s;
  // `lin` is at the estimate the graph holds now.
  F.kept.graph = graph;
  F.kept.values = EstimateKey(*graph);
  F.kept.covered.clear();
  for (const Variable& v : graph->variables())  // free variables no factor uses have a zero gradient in lin
    if (graph->IsFree(v) && F.blocks.count(v.name)) F.kept.covered.insert(v.name);
  F.kept.lin = std::move(lin);
  F.kept.spare.swap(next.J);
  return finish();
}

bool CachedGradient(const InformationFactor& factor, const EstimatorGraph& graph, const std::vector<std::string>& names,
                    std::map<std::string, Eigen::VectorXd>* gradient) {
  const InformationFactor::Impl& F = factor.impl();
  if (F.kept.graph != &graph || F.kept.values != EstimateKey(graph)) return false;
  std::map<std::string, Eigen::VectorXd> out;
  for (const std::string& name : names) {
    if (!F.kept.covered.count(name)) return false;
    const auto& b = F.blocks.at(name);
    out[name] = F.kept.lin.gradient.segment(b.offset, b.tangent);
  }
  *gradient = std::move(out);
  return true;
}

Eigen::VectorXd FactorGradient(const InformationFactor& factor, const EstimatorGraph& graph) {
  const InformationFactor::Impl& F = factor.impl();
  std::vector<std::string> names;
  for (const Variable& v : graph.variables())
    if (graph.IsFree(v) && F.blocks.count(v.name)) names.push_back(v.name);
  if (F.graph == &graph && F.key == EstimateKey(graph)) return F.gradient;  // where it was formed
  std::map<std::string, Eigen::VectorXd> g;
  if (!CachedGradient(factor, graph, names, &g)) {
    // Variables no factor uses have a zero gradient; ComputeGradient gives them zeros too.
    g = ComputeGradient(graph, names);
  }
  Eigen::VectorXd out = Eigen::VectorXd::Zero(F.n);
  for (const auto& [name, gv] : g) out.segment(F.blocks.at(name).offset, gv.size()) = gv;
  return out;
}

std::vector<SplitTestResult> SplitScoreTests(const EstimatorGraph& graph, const InformationFactor& factor,
                                             const std::vector<std::string>& held_names,
                                             const std::vector<SplitTest>& tests, int num_threads) {
  const InformationFactor::Impl& F = factor.impl();
  std::vector<SplitTestResult> out(tests.size());
  auto fail_all = [&](const std::string& message) {
    for (auto& r : out) r.message = message;
    return out;
  };
  const auto rotation = MakeRotationManifold();
  const auto fixed_norm = MakeFixedNormManifold();
  const std::set<std::string> held(held_names.begin(), held_names.end());
  std::string message;
  const std::vector<FreeSlot> slots = MakeSlots(graph, F, held, rotation.get(), fixed_norm.get(), &message);
  if (!message.empty()) return fail_all(message);
  std::unordered_map<const double*, const FreeSlot*> slot_of;
  std::set<std::string> moving;
  for (const FreeSlot& s : slots) {
    slot_of[s.data] = &s;
    if (!s.held) moving.insert(s.name);
  }
  std::vector<std::string> not_moving;
  for (const auto& [name, b] : F.blocks)
    if (!moving.count(name)) not_moving.push_back(name);
  const SubsetSolver solver(F, not_moving);  // (H0_SS)^-1
  if (!solver.error().empty()) return fail_all(solver.error());
  const JacobianLayout layout(graph, slot_of);
  // The last refit's linearisation, if it is of this graph at this estimate (same free variables,
  // so the same layout); else one evaluation of every factor.
  Linearization own;
  const bool reuse = F.kept.graph == &graph && F.kept.lin.J.size() == layout.values &&
                     F.kept.lin.r.size() == layout.total_rows && F.kept.values == EstimateKey(graph);
  if (!reuse && !Linearize(graph, layout, F.n, num_threads, &own, /*keep_residuals=*/true))
    return fail_all("a factor cannot be evaluated at the estimate");
  const Linearization& lin = reuse ? F.kept.lin : own;
  Eigen::VectorXd g_S = lin.gradient;
  solver.ZeroHeld(&g_S);
  const Eigen::VectorXd x_S = solver.Solve(g_S);  // (H_SS)^-1 g_S

  // The tested variables' coordinates within each part's delta (one block of d values per part
  // j >= 1).
  std::vector<std::map<const FreeSlot*, int>> col_of(tests.size());
  std::vector<int> dims(tests.size(), 0);
  for (size_t ti = 0; ti < tests.size(); ++ti) {
    VICAL_CHECK(tests[ti].part.size() == graph.factors().size() && tests[ti].num_parts >= 2);
    for (const std::string& name : tests[ti].tested) {
      const auto it = std::find_if(slots.begin(), slots.end(), [&](const FreeSlot& s) { return s.name == name; });
      if (it == slots.end() || it->held) {
        out[ti].message = "variable '" + name + "' is not estimated by this model";
        break;
      }
      col_of[ti][&*it] = dims[ti];
      dims[ti] += it->tangent;
    }
  }
  // The tests in batches of at most kColumns columns of H_Sd: each batch's H_dS (H_SS)^-1 H_Sd
  // comes from one forward substitution of all its columns together (memory: three n x kColumns
  // matrices).
  constexpr int kColumns = 48;
  for (size_t first = 0; first < tests.size();) {
    size_t last = first;
    int columns = 0;
    for (; last < tests.size(); ++last) {
      const int m = out[last].message.empty() ? (tests[last].num_parts - 1) * dims[last] : 0;
      if (last > first && columns + m > kColumns) break;
      columns += m;
    }
    // Per test of the batch the parts' information H_dd and gradient g_delta, and H_Sd as columns
    // of B (rows: the factor's coordinates).
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(F.n, columns);
    std::vector<Eigen::VectorXd> g_delta(last - first);
    std::vector<Eigen::MatrixXd> H_dd(last - first);
    std::vector<int> first_column(last - first, 0);
    Eigen::MatrixXd J_beta;
    for (size_t ti = first, c0 = 0; ti < last; ++ti) {
      ThrowIfStopRequested("while testing constancy");
      first_column[ti - first] = static_cast<int>(c0);
      if (!out[ti].message.empty()) continue;
      const SplitTest& test = tests[ti];
      const int d = dims[ti], m = (test.num_parts - 1) * d;
      Eigen::VectorXd& g = g_delta[ti - first];
      Eigen::MatrixXd& Hdd = H_dd[ti - first];
      g.setZero(m);
      Hdd.setZero(m, m);
      for (size_t fi = 0; fi < graph.factors().size(); ++fi) {
        const int part = test.part[fi];
        if (part < 1) continue;
        VICAL_CHECK(part < test.num_parts);
        const int R = layout.rows[fi];
        // The factor's Jacobian with respect to the tested variables: J_f,beta (R x d).
        J_beta.setZero(R, d);
        bool uses = false;
        for (size_t e = layout.first[fi]; e < layout.first[fi + 1]; ++e) {
          const auto& en = layout.entries[e];
          const auto c = col_of[ti].find(en.slot);
          if (c == col_of[ti].end()) continue;
          J_beta.middleCols(c->second, en.slot->tangent) =
              Eigen::Map<const RowMajor>(lin.J.data() + en.at, R, en.slot->tangent);
          uses = true;
        }
        if (!uses) continue;
        const int row = (part - 1) * d;
        const Eigen::Map<const Eigen::VectorXd> r(lin.r.data() + layout.first_row[fi], R);
        g.segment(row, d).noalias() += J_beta.transpose() * r;
        Hdd.block(row, row, d, d).noalias() += J_beta.transpose() * J_beta;
        for (size_t e = layout.first[fi]; e < layout.first[fi + 1]; ++e) {
          const auto& en = layout.entries[e];
          B.block(en.slot->offset, c0 + row, en.slot->tangent, d).noalias() +=
              Eigen::Map<const RowMajor>(lin.J.data() + en.at, R, en.slot->tangent).transpose() * J_beta;
        }
      }
      c0 += m;
    }
    // u's second term before Gram zeroes B's held rows (x_S is zero there already).
    const Eigen::VectorXd Bx = B.transpose() * x_S;
    const Eigen::MatrixXd G = columns > 0 ? solver.Gram(std::move(B)) : Eigen::MatrixXd();

    for (size_t ti = first; ti < last; ++ti) {
      SplitTestResult& res = out[ti];
      if (!res.message.empty()) continue;
      const int d = dims[ti], k = tests[ti].num_parts - 1, m = k * d, c0 = first_column[ti - first];
      // Profile the model's moving variables out: M = H_dd - H_dS (H_SS)^-1 H_Sd, and the score
      // with the model's own remaining gradient taken out, u = g_delta - H_dS (H_SS)^-1 g_S.
      const Eigen::MatrixXd M = H_dd[ti - first] - G.block(c0, c0, m, m);
      const Eigen::VectorXd u = g_delta[ti - first] - Bx.segment(c0, m);
      // M's pseudo-inverse, in coordinates scaled by its diagonal: directions the parts do not
      // determine separately (e.g. a lever arm along an axis the motion never excites in one part)
      // are dropped, and the degrees of freedom with them.
      Eigen::VectorXd scale = M.diagonal().cwiseMax(0.0).cwiseSqrt();
      for (int i = 0; i < m; ++i) scale[i] = scale[i] > 0 ? 1.0 / scale[i] : 0.0;
      const Eigen::MatrixXd Ms = scale.asDiagonal() * M * scale.asDiagonal();
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (Ms + Ms.transpose()));
      const double lmax = eig.eigenvalues().maxCoeff();
      Eigen::MatrixXd C = Eigen::MatrixXd::Zero(m, m);
      int rank = 0;
      for (int i = 0; i < m; ++i) {
        const double l = eig.eigenvalues()[i];
        if (!(l > 1e-8 * lmax)) continue;
        C += eig.eigenvectors().col(i) * eig.eigenvectors().col(i).transpose() / l;
        ++rank;
      }
      if (rank == 0) {
        res.message = "the parts do not determine the tested variables separately";
        continue;
      }
      C = scale.asDiagonal() * C * scale.asDiagonal();  // back to the variables' coordinates
      const Eigen::VectorXd step = -C * u;
      res.ok = true;
      res.dof = rank;
      res.statistic = std::max(0.0, -u.dot(step));
      for (int j = 0; j < k; ++j) {
        res.difference.push_back(step.segment(j * d, d));
        res.sigma.push_back(C.diagonal().segment(j * d, d).cwiseMax(0.0).cwiseSqrt());
      }
    }
    first = last;
  }
  if (!reuse) {
    // Kept for the next test or refit at this estimate (discovery tests a candidate's constancy,
    // then refits it from the same estimate).
    F.kept.spare.swap(F.kept.lin.J);
    F.kept.lin = std::move(own);
    F.kept.graph = &graph;
    F.kept.values = EstimateKey(graph);
    F.kept.covered.clear();
    for (const Variable& v : graph.variables())
      if (graph.IsFree(v) && F.blocks.count(v.name)) F.kept.covered.insert(v.name);
  }
  return out;
}

namespace {
// A Rademacher sign (+1 or -1) drawn from (factor, row, probe) alone: the probes do not depend on
// the thread count or on the order the factors are visited in.
double ProbeSign(uint64_t factor, uint64_t row, uint64_t probe) {
  uint64_t x = factor * 0x9E3779B97F4A7C15ull ^ (row + 1) * 0xBF58476D1CE4E5B9ull ^ (probe + 1) * 0x94D049BB133111EBull;
  x ^= x >> 30;  // splitmix64's finaliser
  x *= 0xBF58476D1CE4E5B9ull;
  x ^= x >> 27;
  x *= 0x94D049BB133111EBull;
  x ^= x >> 31;
  return (x & 1) ? 1.0 : -1.0;
}

// Per block of an evaluator: its first coordinate in the information factor `F` (which must hold
// every free variable of the evaluator's graph).
std::vector<int> FactorOffsets(const FactorEvaluator& ev, const InformationFactor::Impl& F) {
  std::vector<int> offset;
  for (const FactorEvaluator::Block& b : ev.blocks()) {
    const auto it = F.blocks.find(b.variable->name);
    VICAL_CHECK_MSG(it != F.blocks.end() && it->second.tangent == b.tangent,
                    "variable '" << b.variable->name << "' is not in the information factor");
    offset.push_back(it->second.offset);
  }
  return offset;
}

// m[key] += v, inserting v where the key is new.
template <typename Map, typename Value>
void AddTo(Map* m, const typename Map::key_type& key, const Value& v) {
  auto [it, added] = m->try_emplace(key, v);
  if (!added) it->second += v;
}

}  // namespace

std::map<std::string, KindRedundancy> ResidualRedundancy(const EstimatorGraph& graph, const InformationFactor& factor,
                                                        int probes, int num_threads) {
  VICAL_CHECK(probes >= 2);
  const InformationFactor::Impl& F = factor.impl();
  // tr(H^-1 H_k) = tr(J_k H^-1 J_k^T): the trace of kind k's block of the hat matrix, symmetric with
  // eigenvalues in [0, 1]. Its Hutchinson estimate with probes w in kind k's residual space,
  // w^T J_k H^-1 J_k^T w = u^T H^-1 u with u = J_k^T w, has variance 2 ||J_k H^-1 J_k^T||_F^2 / probes,
  // at most 2 tr / probes. (Probes z in the parameter space, z^T H^-1 H_k z, carry the variance of
  // the unsymmetric product H^-1 H_k: beside the direct error's 2 10^5 grey levels it measured a
  // few hundred components on an IMU kind of 4 10^3, enough to decide a BIC comparison by chance.)
  // One pass over the factors builds u for every kind and probe, one solve gives H^-1 u.
  const FactorEvaluator ev(graph, num_threads);
  const std::vector<int> offset = FactorOffsets(ev, F);
  // The measurement kinds, each factor's index into them (-1: a prior).
  std::map<std::string, KindRedundancy> out;
  std::vector<std::string> kinds;
  std::vector<int> kind_of(graph.factors().size(), -1);
  for (size_t fi = 0; fi < graph.factors().size(); ++fi) {
    const Factor& f = graph.factors()[fi];
    if (f.measurement_dim == 0) continue;
    auto it = std::find(kinds.begin(), kinds.end(), f.kind);
    if (it == kinds.end()) it = kinds.insert(kinds.end(), f.kind);
    kind_of[fi] = static_cast<int>(it - kinds.begin());
    out[f.kind].components += static_cast<double>(f.num_measurements) * f.measurement_dim;
  }
  const int K = static_cast<int>(kinds.size());
  ThrowIfStopRequested("while estimating the noise levels");
  const int T = ev.num_parts();
  std::vector<Eigen::MatrixXd> U(T, Eigen::MatrixXd::Zero(F.n, K * probes));  // per part: column k probes + p
  std::vector<Eigen::VectorXd> squares(T, Eigen::VectorXd::Zero(K));
  std::string error;
  const bool ok = ev.ForEach(
      [&](int t, const FactorEvaluator::Linearized& f) {
        const int k = kind_of[f.factor];
        if (k < 0) return;
        squares[t][k] += Eigen::Map<const Eigen::VectorXd>(f.r, f.rows).squaredNorm();
        if (f.cols == 0) return;
        Eigen::MatrixXd W(f.rows, probes);
        for (int p = 0; p < probes; ++p)
          for (int i = 0; i < f.rows; ++i) W(i, p) = ProbeSign(f.factor, i, p);
        const Eigen::Map<const RowMajor> J(f.J, f.rows, f.cols);
        const Eigen::MatrixXd JtW = J.transpose() * W;
        for (int i = 0; i < f.num_blocks; ++i) {
          const int tangent = ev.blocks()[f.block[i]].tangent, o = offset[f.block[i]];
          U[t].block(o, k * probes, tangent, probes) += JtW.middleRows(f.column[i], tangent);
        }
      },
      &error);
  VICAL_CHECK_MSG(ok, error);
  for (int t = 1; t < T; ++t) {
    U[0] += U[t];
    squares[0] += squares[t];
  }
  U.resize(1);
  const Eigen::MatrixXd Y = F.SolveMany(U[0]);
  for (int k = 0; k < K; ++k) {
    Eigen::VectorXd x(probes);
    for (int p = 0; p < probes; ++p) x[p] = U[0].col(k * probes + p).dot(Y.col(k * probes + p));
    const double mean = x.mean();
    const double var = (x.array() - mean).square().sum() / (probes - 1);
    KindRedundancy& r = out[kinds[k]];
    r.squared_sum = squares[0][k];
    r.absorbed = mean;
    r.absorbed_se = std::sqrt(var / probes);
  }
  return out;
}

ClusteredCovarianceResult ClusteredCovariance(const EstimatorGraph& graph, const InformationFactor& factor,
                                              int64_t window_ns, int num_threads) {
  VICAL_CHECK(window_ns >= 0);
  const InformationFactor::Impl& F = factor.impl();
  VICAL_CHECK_MSG(F.graph == &graph && F.key == EstimateKey(graph),
                  "the clustered covariance needs the information factor of this graph at its current estimate");
  const Eigen::MatrixXd& X = F.CalibrationColumns();  // H^-1 E
  const int m = F.num_calibration;
  const FactorEvaluator ev(graph, num_threads);
  const std::vector<int> offset = FactorOffsets(ev, F);
  const auto& factors = graph.factors();
  auto cluster_of = [&](size_t fi) -> int64_t {
    const int64_t t = factors[fi].t_ns;
    if (window_ns == 0) return static_cast<int64_t>(fi);
    return t >= 0 ? t / window_ns : -((-t + window_ns - 1) / window_ns);
  };
  // Per cluster: its score s_c and H_c X by rows of H (a cluster can straddle two parts).
  struct Cluster {
    Eigen::VectorXd score;
    std::map<int, Eigen::MatrixXd> HX;  // first row -> rows (tangent x m)
    Cluster& operator+=(const Cluster& o) {
      score += o.score;
      for (const auto& [row, M] : o.HX) AddTo(&HX, row, M);
      return *this;
    }
  };
  const int T = ev.num_parts();
  std::vector<std::map<int64_t, Cluster>> parts(T);
  std::string error;
  const bool ok = ev.ForEach(
      [&](int t, const FactorEvaluator::Linearized& f) {
        if (factors[f.factor].measurement_dim == 0 || f.cols == 0) return;
        const Eigen::Map<const RowMajor> J(f.J, f.rows, f.cols);
        Eigen::MatrixXd Xf(f.cols, m);  // X's rows of the factor's columns
        for (int i = 0; i < f.num_blocks; ++i) {
          const int tangent = ev.blocks()[f.block[i]].tangent;
          Xf.middleRows(f.column[i], tangent) = X.middleRows(offset[f.block[i]], tangent);
        }
        const Eigen::MatrixXd A = J * Xf;  // rows x m
        Cluster& c = parts[t][cluster_of(f.factor)];
        if (c.score.size() == 0) c.score = Eigen::VectorXd::Zero(m);
        c.score.noalias() += A.transpose() * Eigen::Map<const Eigen::VectorXd>(f.r, f.rows);
        const Eigen::MatrixXd HX = J.transpose() * A;  // cols x m
        for (int i = 0; i < f.num_blocks; ++i) {
          const int tangent = ev.blocks()[f.block[i]].tangent;
          AddTo(&c.HX, offset[f.block[i]], Eigen::MatrixXd(HX.middleRows(f.column[i], tangent)));
        }
      },
      &error);
  VICAL_CHECK_MSG(ok, error);
  std::vector<const Cluster*> clusters;
  for (int t = 1; t < T; ++t)
    for (const auto& [id, c] : parts[t]) AddTo(&parts[0], id, c);
  for (const auto& [id, c] : parts[0]) clusters.push_back(&c);
  ClusteredCovarianceResult out;
  out.clusters = static_cast<int>(clusters.size());
  out.scores = Eigen::MatrixXd::Zero(m, m);
  for (const Cluster* c : clusters) out.scores.selfadjointView<Eigen::Lower>().rankUpdate(c->score);
  out.scores.triangularView<Eigen::StrictlyUpper>() = out.scores.transpose();
  // The absorbed part, |L^-1 H_c X|^2 per cluster, on threads.
  const int threads = ThreadsFor(clusters.size(), num_threads);
  std::vector<Eigen::MatrixXd> absorbed(threads, Eigen::MatrixXd::Zero(m, m));
  auto run = [&](int t) {
    Eigen::MatrixXd W(F.n, m);
    for (size_t k = t; k < clusters.size(); k += threads) {
      W.setZero();
      for (const auto& [row, M] : clusters[k]->HX) W.middleRows(row, M.rows()) = M;
      const Eigen::MatrixXd Y = F.SolveLower(W);
      absorbed[t].noalias() += Y.transpose() * Y;
    }
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < threads; ++t) workers.emplace_back(run, t);
  run(0);
  for (auto& w : workers) w.join();
  out.joint = out.scores;
  for (const Eigen::MatrixXd& a : absorbed) out.joint += a;
  return out;
}

DecreasePredictor::DecreasePredictor(const InformationFactor& factor, const Eigen::VectorXd& g) {
  const InformationFactor::Impl& F = factor.impl();
  VICAL_CHECK(g.size() == F.n);
  const Eigen::VectorXd x = F.Solve(g);
  g_x_ = g.dot(x);
  const Eigen::MatrixXd& X = F.CalibrationColumns();
  std::vector<int> row_of(F.num_calibration, -1);  // per calibration coordinate: its row in H0
  for (const auto& [name, b] : F.blocks) {
    if (b.calibration_column < 0) continue;
    calibration_[name] = {b.calibration_column, b.tangent};
    for (int i = 0; i < b.tangent; ++i) row_of[b.calibration_column + i] = b.offset + i;
  }
  w_.resize(F.num_calibration);
  C_.resize(F.num_calibration, F.num_calibration);
  for (int i = 0; i < F.num_calibration; ++i) {
    w_[i] = x[row_of[i]];
    C_.row(i) = X.row(row_of[i]);
  }
}

double DecreasePredictor::Decrease(const std::vector<std::string>& held,
                                   std::map<std::string, Eigen::VectorXd>* step) const {
  std::vector<int> R;
  for (const std::string& name : held) {
    const auto it = calibration_.find(name);
    VICAL_CHECK_MSG(it != calibration_.end(),
                    "variable '" << name << "' of the information factor is held but is not a calibration variable");
    for (int i = 0; i < it->second.second; ++i) R.push_back(it->second.first + i);
  }
  const int r = static_cast<int>(R.size());
  Eigen::VectorXd w_R(r);
  Eigen::MatrixXd C_R(C_.rows(), r);  // C_.R
  for (int j = 0; j < r; ++j) {
    w_R[j] = w_[R[j]];
    C_R.col(j) = C_.col(R[j]);
  }
  Eigen::MatrixXd C_RR(r, r);
  for (int i = 0; i < r; ++i) C_RR.row(i) = C_R.row(R[i]);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(C_RR);
  const Eigen::VectorXd z = r > 0 ? Eigen::VectorXd(ldlt.solve(w_R)) : Eigen::VectorXd();
  if (step) {
    Eigen::VectorXd s = -w_;
    if (r > 0) s.noalias() += C_R * z;
    for (int i : R) s[i] = 0.0;
    step->clear();
    for (const auto& [name, at] : calibration_) (*step)[name] = s.segment(at.first, at.second);
  }
  return 0.5 * (g_x_ - (r > 0 ? w_R.dot(z) : 0.0));
}

}  // namespace vical

#include "core/solver/solver.h"

#include <ceres/evaluation_callback.h>
#include <atomic>
#include <ceres/ceres.h>

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <chrono>
#include <cstdio>
#include <algorithm>
#include <thread>
#include <unordered_map>

#include "core/estimator/spline_factor.h"
#include "core/geometry/manifolds.h"
#include "core/solver/information_factor_impl.h"
#include "core/solver/parallel.h"
#include "core/util/error.h"

namespace vical {
namespace {

struct BuiltProblem {
  std::unique_ptr<ceres::Problem> problem;
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds;
  std::vector<ceres::ResidualBlockId> residual_ids;
};

// Ceres calls it on the solving thread before every evaluation of the residuals or Jacobians, so a
// stop request is seen between the evaluations and linear solves of an iteration, not only at its
// end. Throwing unwinds through Ceres's minimiser (plain C++ with owning objects; the evaluations on
// the thread pool start after this call), and the problem is discarded with the stopped run.
class StopAtEvaluation : public ceres::EvaluationCallback {
 public:
  explicit StopAtEvaluation(const StopCheck& stop) : stop_(stop) {}
  void PrepareForEvaluation(bool, bool) override { ThrowIfStopped(stop_, "during the optimisation"); }

 private:
  const StopCheck& stop_;
};

BuiltProblem Build(const EstimatorGraph& graph, ceres::EvaluationCallback* evaluation_callback = nullptr) {
  BuiltProblem b;
  ceres::Problem::Options po;
  po.evaluation_callback = evaluation_callback;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.enable_fast_removal = false;
  b.problem = std::make_unique<ceres::Problem>(po);
  ceres::Problem& p = *b.problem;
  for (const Variable& v : graph.variables()) {
    ceres::Manifold* m = nullptr;
    if (v.manifold == ManifoldKind::kRotation) {
      b.manifolds.push_back(MakeRotationManifold());
      m = b.manifolds.back().get();
    } else if (v.manifold == ManifoldKind::kFixedNorm) {
      b.manifolds.push_back(MakeFixedNormManifold());
      m = b.manifolds.back().get();
    }
    p.AddParameterBlock(v.data, v.size, m);
  }
  for (const Factor& f : graph.factors())
    b.residual_ids.push_back(p.AddResidualBlock(f.cost.get(), f.loss.get(), f.blocks));
  for (const Variable& v : graph.variables()) {
    if (!graph.IsFree(v)) {
      p.SetParameterBlockConstant(v.data);
    }
    // Interval variables (the time offset) are not given to Ceres as bounds: bounded problems make
    // Ceres project every step with an extra gradient evaluation. A step that leaves the padded
    // interval fails to evaluate and is rejected like any other unsuccessful step.
  }
  return b;
}

class ProgressForwarder : public ceres::IterationCallback {
 public:
  ProgressForwarder(const ProgressCallback& cb, int max_iterations, const vical::IterationCallback& iteration,
                    const StopCheck& stop)
      : cb_(cb), max_(max_iterations), iteration_(iteration), stop_(stop) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (iteration_) iteration_({"levenberg-marquardt", s.iteration, s.cost});
    // Called on the solving thread, like StopAtEvaluation: the exception unwinds the same way.
    ThrowIfStopped(stop_, "during the optimisation (iteration " + std::to_string(s.iteration) + ")");
    if (cb_) {
      ProgressEvent e;
      e.stage = "optimise";
      e.fraction = std::min(1.0, static_cast<double>(s.iteration) / max_);
      char buf[128];
      std::snprintf(buf, sizeof buf, "iteration %d, cost %.6g", s.iteration, s.cost);
      e.message = buf;
      cb_(e);
    }
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const ProgressCallback& cb_;
  int max_;
  const vical::IterationCallback& iteration_;  // not ceres::IterationCallback, this class's base
  const StopCheck& stop_;
};

}  // namespace

void SolverOptions::Check() const {
  if (max_iterations < 1) VICAL_THROW("solver.max_iterations must be at least 1");
  if (num_threads < 1) VICAL_THROW("solver.num_threads must be at least 1");
  if (!(initial_trust_region_radius > 0)) VICAL_THROW("solver.initial_trust_region_radius must be positive");
  if (!(function_tolerance > 0) || !(gradient_tolerance > 0) || !(parameter_tolerance > 0))
    VICAL_THROW("solver tolerances must be positive");
}

SolverSummary Solve(EstimatorGraph* graph, const SolverOptions& options, const ProgressCallback& progress,
                    const IterationCallback& iteration) {
  options.Check();
  const StopCheck stop = CurrentStopCheck();
  ThrowIfStopped(stop, "before the optimisation");
  StopAtEvaluation stop_at_evaluation(stop);
  BuiltProblem b = Build(*graph, stop ? &stop_at_evaluation : nullptr);
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  so.num_threads = options.num_threads;
  so.max_num_iterations = options.max_iterations;
  so.initial_trust_region_radius = options.initial_trust_region_radius;
  so.function_tolerance = options.function_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.minimizer_progress_to_stdout = options.verbose;
  so.logging_type = options.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  ProgressForwarder forward(progress, options.max_iterations, iteration, stop);
  so.callbacks.push_back(&forward);
  ceres::Solver::Summary s;
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(so, b.problem.get(), &s);
  if (options.verbose) std::printf("%s\n", s.FullReport().c_str());
  SolverSummary out;
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.iterations = static_cast<int>(s.iterations.size()) - 1;
  out.initial_cost = s.initial_cost;
  out.final_cost = s.final_cost;
  out.converged = s.termination_type == ceres::CONVERGENCE;
  out.termination = ceres::TerminationTypeToString(s.termination_type);
  out.message = s.message;
  out.linear_solver = std::string(ceres::LinearSolverTypeToString(s.linear_solver_type_used)) + " (" +
                      ceres::SparseLinearAlgebraLibraryTypeToString(s.sparse_linear_algebra_library_type) + ")";
  out.evaluator_s = s.residual_evaluation_time_in_seconds + s.jacobian_evaluation_time_in_seconds;
  out.linear_solver_s = s.linear_solver_time_in_seconds;
  out.num_parameters = s.num_effective_parameters_reduced;  // estimated: constant blocks excluded
  out.num_residuals = s.num_residuals;
  if (s.termination_type == ceres::FAILURE) VICAL_THROW("optimisation failed: " << s.message);
  return out;
}

std::vector<std::vector<double>> EvaluateResiduals(const EstimatorGraph& graph, const std::string& only_kind) {
  std::vector<std::vector<double>> out;
  out.reserve(graph.factors().size());
  std::vector<const double*> params;
  for (const Factor& f : graph.factors()) {
    if (!only_kind.empty() && f.kind != only_kind) {
      out.emplace_back();
      continue;
    }
    std::vector<double> r(f.cost->num_residuals(), std::numeric_limits<double>::quiet_NaN());
    params.assign(f.blocks.begin(), f.blocks.end());
    if (const auto* sf = dynamic_cast<const SplineFactor*>(f.cost.get())) {
      r.assign(sf->num_raw_residuals(), std::numeric_limits<double>::quiet_NaN());
      sf->EvaluateRaw(params.data(), r.data());
    } else {
      f.cost->Evaluate(params.data(), r.data(), nullptr);
    }
    out.push_back(std::move(r));
  }
  return out;
}

CovarianceResult ConditionalCovariance(const CovarianceResult& joint, const EstimatorGraph& graph) {
  CovarianceResult res;
  if (!joint.ok) {
    res.message = joint.message;
    return res;
  }
  std::vector<int> a, b;  // coordinates in joint.joint: kept, held
  std::vector<const Variable*> kept;
  for (const Variable& v : graph.variables()) {
    if (!v.calibration || !graph.IsFree(v)) continue;
    const auto it = joint.offsets.find(v.name);
    if (it == joint.offsets.end()) {
      res.message = "variable '" + v.name + "' is not in the joint covariance";
      return res;
    }
    kept.push_back(&v);
    res.names.push_back(v.name);
    res.offsets[v.name] = static_cast<int>(a.size());
    res.tangent_sizes[v.name] = v.tangent_size();
    for (int i = 0; i < v.tangent_size(); ++i) a.push_back(it->second + i);
  }
  for (const auto& [name, off] : joint.offsets)
    if (!res.offsets.count(name))
      for (int i = 0; i < joint.tangent_sizes.at(name); ++i) b.push_back(off + i);
  auto sub = [&](const std::vector<int>& r, const std::vector<int>& c) {
    Eigen::MatrixXd M(r.size(), c.size());
    for (size_t i = 0; i < r.size(); ++i)
      for (size_t j = 0; j < c.size(); ++j) M(i, j) = joint.joint(r[i], c[j]);
    return M;
  };
  res.joint = sub(a, a);
  if (!b.empty()) {
    const Eigen::MatrixXd C_ab = sub(a, b);
    res.joint -= C_ab * sub(b, b).ldlt().solve(C_ab.transpose());
  }
  const auto fixed_norm = MakeFixedNormManifold();
  for (const Variable* v : kept) {
    const int o = res.offsets[v->name], t = v->tangent_size();
    Eigen::MatrixXd C = res.joint.block(o, o, t, t);
    if (v->manifold == ManifoldKind::kFixedNorm) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P(v->size, t);
      fixed_norm->PlusJacobian(v->data, P.data());
      C = P * C * P.transpose();
    }
    res.blocks[v->name] = C;
  }
  res.ok = true;
  return res;
}

std::map<std::string, Eigen::VectorXd> ComputeGradient(const EstimatorGraph& graph,
                                                       const std::vector<std::string>& variables) {
  std::unordered_map<const double*, const Variable*> wanted;
  std::map<std::string, Eigen::VectorXd> out;
  for (const std::string& name : variables) {
    const Variable* v = graph.Find(name);
    if (!v) VICAL_THROW("gradient: no variable '" << name << "'");
    wanted[v->data] = v;
    out[name] = Eigen::VectorXd::Zero(v->tangent_size());
  }
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const auto rotation = MakeRotationManifold();
  const auto fixed_norm = MakeFixedNormManifold();
  const auto& factors = graph.factors();
  const int T = ThreadsFor(factors.size(), 2);
  std::vector<std::map<std::string, Eigen::VectorXd>> sums(T, out);
  std::vector<std::string> failed(T);
  ParallelRanges(factors.size(), T, [&](int t, size_t begin, size_t end) {
    std::vector<const double*> params;
    std::vector<double*> jptr;
    std::vector<RowMajor> J;
    std::vector<double> r;
    for (size_t fi = begin; fi < end && failed[t].empty(); ++fi) {
      const Factor& f = factors[fi];
      const size_t nb = f.blocks.size();
      bool touches = false;
      jptr.assign(nb, nullptr);
      J.resize(nb);
      for (size_t b = 0; b < nb; ++b)
        if (wanted.count(f.blocks[b])) {
          touches = true;
          J[b].resize(f.cost->num_residuals(), f.cost->parameter_block_sizes()[b]);
          jptr[b] = J[b].data();
        }
      if (!touches) continue;
      r.resize(f.cost->num_residuals());
      params.assign(f.blocks.begin(), f.blocks.end());
      if (!f.cost->Evaluate(params.data(), r.data(), jptr.data())) {
        failed[t] = f.kind;
        return;
      }
      const Eigen::Map<const Eigen::VectorXd> rv(r.data(), static_cast<long>(r.size()));
      for (size_t b = 0; b < nb; ++b) {
        if (!jptr[b]) continue;
        const Variable* v = wanted.at(f.blocks[b]);
        const ceres::Manifold* m = v->manifold == ManifoldKind::kRotation    ? rotation.get()
                                   : v->manifold == ManifoldKind::kFixedNorm ? fixed_norm.get()
                                                                             : nullptr;
        if (m) {
          RowMajor P(m->AmbientSize(), m->TangentSize());
          m->PlusJacobian(f.blocks[b], P.data());
          sums[t][v->name] += (J[b] * P).transpose() * rv;
        } else {
          sums[t][v->name] += J[b].transpose() * rv;
        }
      }
    }
  });
  for (int t = 0; t < T; ++t) {
    if (!failed[t].empty()) VICAL_THROW("gradient: a factor of kind '" << failed[t] << "' could not be evaluated");
    for (auto& [name, g] : out) g += sums[t].at(name);
  }
  return out;
}

CovarianceResult ComputeCovarianceReference(const EstimatorGraph& graph) {
  CovarianceResult res;
  BuiltProblem b = Build(graph);
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;
  co.num_threads = 2;
  ceres::Covariance cov(co);
  std::vector<const double*> blocks;
  for (const Variable& v : graph.variables())
    if (v.calibration && graph.IsFree(v)) blocks.push_back(v.data);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (auto* a : blocks)
    for (auto* c : blocks) pairs.emplace_back(a, c);
  if (!cov.Compute(pairs, b.problem.get())) {
    res.message = "ceres covariance failed";
    return res;
  }
  for (const Variable& v : graph.variables()) {
    if (!v.calibration || !graph.IsFree(v)) continue;
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(v.tangent_size(), v.tangent_size());
    cov.GetCovarianceBlockInTangentSpace(v.data, v.data, C.data());
    res.blocks[v.name] = C;
    res.names.push_back(v.name);
  }
  res.ok = true;
  return res;
}

namespace {

// The upper block triangle of the symmetric H = J^T J, stored column-compressed with full dense
// blocks (CHOLMOD reads only the upper triangle of a symmetric matrix, so the lower half of the
// diagonal blocks is ignored). Variables are blocks in elimination order.
class BlockUpperMatrix {
 public:
  BlockUpperMatrix(std::vector<int> block_sizes, const std::vector<std::vector<int>>& factor_blocks)
      : size_(std::move(block_sizes)), offset_(size_.size() + 1, 0) {
    const size_t B = size_.size();
    for (size_t b = 0; b < B; ++b) offset_[b + 1] = offset_[b] + size_[b];
    rows_of_.resize(B);
    for (const auto& ids : factor_blocks)
      for (int a : ids)
        for (int b : ids)
          if (a <= b) rows_of_[b].push_back(a);
    row_offset_.resize(B);
    for (size_t b = 0; b < B; ++b) {
      auto& r = rows_of_[b];
      std::sort(r.begin(), r.end());
      r.erase(std::unique(r.begin(), r.end()), r.end());
      int off = 0;
      for (int a : r) {
        row_offset_[b].push_back(off);
        off += size_[a];
      }
      column_height_.push_back(off);
    }
    colptr_.assign(offset_[B] + 1, 0);
    for (size_t b = 0; b < B; ++b)
      for (int c = 0; c < size_[b]; ++c) colptr_[offset_[b] + c + 1] = colptr_[offset_[b] + c] + column_height_[b];
    rowidx_.resize(colptr_.back());
    values_.assign(colptr_.back(), 0.0);
    for (size_t b = 0; b < B; ++b)
      for (int c = 0; c < size_[b]; ++c) {
        int* out = &rowidx_[colptr_[offset_[b] + c]];
        for (int a : rows_of_[b])
          for (int r = 0; r < size_[a]; ++r) *out++ = offset_[a] + r;
      }
  }

  // Adds Ja^T Jb (Ja: R x size[a], Jb: R x size[b], a <= b) to block (a, b) of `values` (this
  // matrix's values or a same-sized buffer, so that threads can accumulate separately).
  void Add(int a, int b, const Eigen::MatrixXd& Ja, const Eigen::MatrixXd& Jb, double* values) const {
    const Eigen::MatrixXd blk = Ja.transpose() * Jb;
    const auto& rows = rows_of_[b];
    const int k = static_cast<int>(std::lower_bound(rows.begin(), rows.end(), a) - rows.begin());
    for (int c = 0; c < size_[b]; ++c) {
      double* v = values + colptr_[offset_[b] + c] + row_offset_[b][k];
      for (int r = 0; r < size_[a]; ++r) v[r] += blk(r, c);
    }
  }
  std::vector<double>& values() { return values_; }

  int dim() const { return offset_.back(); }
  int offset(int b) const { return offset_[b]; }
  cholmod_sparse View() {
    cholmod_sparse A{};
    A.nrow = A.ncol = static_cast<size_t>(dim());
    A.nzmax = values_.size();
    A.p = colptr_.data();
    A.i = rowidx_.data();
    A.x = values_.data();
    A.stype = 1;  // symmetric, upper triangle
    A.itype = CHOLMOD_INT;
    A.xtype = CHOLMOD_REAL;
    A.dtype = CHOLMOD_DOUBLE;
    A.sorted = 1;
    A.packed = 1;
    return A;
  }

 private:
  std::vector<int> size_, offset_;
  std::vector<std::vector<int>> rows_of_, row_offset_;
  std::vector<int> column_height_, colptr_, rowidx_;
  std::vector<double> values_;
};

}  // namespace

InformationFactor::InformationFactor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
InformationFactor::~InformationFactor() = default;
double InformationFactor::cost() const { return impl_->cost; }
int InformationFactor::Offset(const std::string& name) const {
  const auto it = impl_->blocks.find(name);
  return it == impl_->blocks.end() ? -1 : it->second.offset;
}
double InformationFactor::NewtonDecrement() const { return 0.5 * impl_->gradient.dot(impl_->Solve(impl_->gradient)); }

CovarianceResult ComputeCovariance(const EstimatorGraph& graph, bool keep_factor) {
  CovarianceResult res;
  // Free variables in time order (knots by the centre of their support, calibration parameters
  // last), so that H is banded apart from its last rows and columns.
  const auto& vars = graph.variables();
  std::vector<size_t> order;
  for (size_t i = 0; i < vars.size(); ++i)
    if (graph.IsFree(vars[i])) order.push_back(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return vars[a].order_key < vars[b].order_key; });
  std::unordered_map<const double*, int> block_of;
  std::vector<int> sizes;
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds;
  for (size_t i : order) {
    block_of[vars[i].data] = static_cast<int>(sizes.size());
    sizes.push_back(vars[i].tangent_size());
    if (vars[i].manifold == ManifoldKind::kRotation) manifolds.push_back(MakeRotationManifold());
    else if (vars[i].manifold == ManifoldKind::kFixedNorm) manifolds.push_back(MakeFixedNormManifold());
    else manifolds.push_back(nullptr);
  }
  std::vector<std::vector<int>> factor_blocks;
  factor_blocks.reserve(graph.factors().size());
  for (const Factor& f : graph.factors()) {
    std::vector<int> ids;
    for (double* p : f.blocks) {
      const auto it = block_of.find(p);
      if (it != block_of.end()) ids.push_back(it->second);
    }
    factor_blocks.push_back(std::move(ids));
  }
  BlockUpperMatrix H(sizes, factor_blocks);
  const int n = H.dim();

  // Offsets of the calibration variables in the result (joint covariance and gradient), per H block.
  std::vector<int> cal_offset(sizes.size(), -1);
  int m = 0;
  for (const Variable& v : graph.variables()) {
    if (!v.calibration || !graph.IsFree(v)) continue;
    res.names.push_back(v.name);
    res.offsets[v.name] = m;
    res.tangent_sizes[v.name] = v.tangent_size();
    cal_offset[block_of.at(v.data)] = m;
    m += v.tangent_size();
  }

  // Accumulate J_f^T J_f factor by factor, with Jacobians in the tangent spaces; two threads,
  // each over half of the factors into its own buffer.
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  // `gradient`: of every free variable, in H's coordinates; `cost`: 1/2 |r|^2.
  const StopCheck stop = CurrentStopCheck();  // read by both threads
  std::atomic<bool> stopped{false};
  auto accumulate = [&](size_t begin, size_t end, double* values, Eigen::VectorXd* gradient, double* cost,
                        std::string* error) {
    std::vector<const double*> params;
    for (size_t fi = begin; fi < end; ++fi) {
      if ((fi - begin) % 1024 == 0 && stop && (stopped || stop())) {
        stopped = true;
        return;
      }
      const Factor& f = graph.factors()[fi];
      const int R = f.cost->num_residuals();
      const size_t nb = f.blocks.size();
      std::vector<RowMajor> J(nb);
      std::vector<double*> jptr(nb, nullptr);
      std::vector<int> ids(nb, -1);
      for (size_t b = 0; b < nb; ++b) {
        const auto it = block_of.find(f.blocks[b]);
        if (it == block_of.end()) continue;
        ids[b] = it->second;
        J[b].resize(R, f.cost->parameter_block_sizes()[b]);
        jptr[b] = J[b].data();
      }
      std::vector<double> r(R);
      params.assign(f.blocks.begin(), f.blocks.end());
      if (!f.cost->Evaluate(params.data(), r.data(), jptr.data())) {
        *error = "a factor of kind '" + f.kind + "' could not be evaluated at the estimate";
        return;
      }
      std::vector<Eigen::MatrixXd> Jt(nb);
      for (size_t b = 0; b < nb; ++b) {
        if (ids[b] < 0) continue;
        if (const auto& m = manifolds[ids[b]]) {
          RowMajor P(m->AmbientSize(), m->TangentSize());
          m->PlusJacobian(f.blocks[b], P.data());
          Jt[b] = J[b] * P;
        } else {
          Jt[b] = J[b];
        }
      }
      const Eigen::Map<const Eigen::VectorXd> rv(r.data(), R);
      *cost += 0.5 * rv.squaredNorm();
      for (size_t b = 0; b < nb; ++b)
        if (ids[b] >= 0) gradient->segment(H.offset(ids[b]), Jt[b].cols()).noalias() += Jt[b].transpose() * rv;
      for (size_t a = 0; a < nb; ++a) {
        if (ids[a] < 0) continue;
        for (size_t b = 0; b < nb; ++b)
          if (ids[b] >= 0 && ids[a] <= ids[b]) H.Add(ids[a], ids[b], Jt[a], Jt[b], values);
      }
    }
  };
  Eigen::VectorXd full_gradient;
  double cost = 0;
  {
    const size_t n_factors = graph.factors().size(), half = n_factors / 2;
    std::vector<double> second(H.values().size(), 0.0);
    Eigen::VectorXd g1 = Eigen::VectorXd::Zero(n), g2 = Eigen::VectorXd::Zero(n);
    double cost1 = 0, cost2 = 0;
    std::string error1, error2;
    std::thread worker(accumulate, half, n_factors, second.data(), &g2, &cost2, &error2);
    accumulate(0, half, H.values().data(), &g1, &cost1, &error1);
    worker.join();
    if (stopped) throw Stopped("while computing the covariance");
    if (!error1.empty() || !error2.empty()) {
      res.message = error1.empty() ? error2 : error1;
      return res;
    }
    for (size_t i = 0; i < second.size(); ++i) H.values()[i] += second[i];
    full_gradient = g1 + g2;
    cost = cost1 + cost2;
    res.gradient.resize(m);
    for (size_t b = 0; b < sizes.size(); ++b)
      if (cal_offset[b] >= 0) res.gradient.segment(cal_offset[b], sizes[b]) = full_gradient.segment(H.offset(b), sizes[b]);
  }

  auto impl = std::make_unique<InformationFactor::Impl>();
  cholmod_common& cc = impl->cc;
  cc.nmethods = 1;
  cc.method[0].ordering = CHOLMOD_AMD;  // less fill than the time order (measured: 4.1M vs 7.6M)
  cholmod_sparse A = H.View();
  cholmod_factor*& L = impl->L;
  L = cholmod_analyze(&A, &cc);
  ThrowIfStopRequested("while computing the covariance");
  const bool factored = L && cholmod_factorize(&A, L, &cc) && L->minor == static_cast<size_t>(n);
  ThrowIfStopRequested("while computing the covariance");
  if (!factored) {
    res.message = "the information matrix is not positive definite: some estimated parameters "
                  "are not observable from this data";
    return res;
  }
  std::unordered_map<const double*, int> offset;
  for (const auto& [p, b] : block_of) offset[p] = H.offset(b);
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds_by_var(vars.size());
  for (size_t i = 0; i < vars.size(); ++i)
    if (vars[i].manifold == ManifoldKind::kFixedNorm) manifolds_by_var[i] = MakeFixedNormManifold();
  // Columns of the calibration variables.
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, m);
  for (const Variable& v : graph.variables()) {
    if (!v.calibration || !graph.IsFree(v)) continue;
    for (int i = 0; i < v.tangent_size(); ++i) E(offset[v.data] + i, res.offsets[v.name] + i) = 1.0;
  }
  cholmod_dense Ed = Eigen::viewAsCholmod(E);
  cholmod_dense* Xd = cholmod_solve(CHOLMOD_A, L, &Ed, &cc);
  const Eigen::Map<const Eigen::MatrixXd> X(static_cast<const double*>(Xd->x), n, m);
  res.joint = E.transpose() * X;
  if (keep_factor) {
    impl->n = n;
    impl->X = X;
    impl->gradient = std::move(full_gradient);
    impl->cost = cost;
    impl->graph = &graph;
    impl->key = EstimateKey(graph);
    for (size_t i : order) {
      const Variable& v = vars[i];
      InformationFactor::Impl::Block b;
      b.offset = offset.at(v.data);
      b.tangent = v.tangent_size();
      b.size = v.size;
      b.manifold = v.manifold;
      if (v.calibration) b.calibration_column = res.offsets.at(v.name);
      impl->blocks[v.name] = b;
    }
  }
  cholmod_free_dense(&Xd, &cc);
  if (keep_factor) res.factor = std::make_shared<const InformationFactor>(std::move(impl));
  for (size_t i = 0; i < graph.variables().size(); ++i) {
    const Variable& v = graph.variables()[i];
    if (!v.calibration || !graph.IsFree(v)) continue;
    const int o = res.offsets[v.name], t = v.tangent_size();
    Eigen::MatrixXd C = res.joint.block(o, o, t, t);
    if (v.manifold == ManifoldKind::kFixedNorm) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P(v.size, t);
      manifolds_by_var[i]->PlusJacobian(v.data, P.data());
      C = P * C * P.transpose();
    }
    res.blocks[v.name] = C;
  }
  res.ok = true;
  return res;
}

}  // namespace vical

#include "core/solver/solver.h"

#include <ceres/evaluation_callback.h>
#include <atomic>
#include <ceres/ceres.h>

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
#include "core/solver/normal_equations.h"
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

// One iteration's cost to the iteration callback and as the stage's progress (both backends).
void ReportIteration(const ProgressCallback& progress, const IterationCallback& iteration, int it, int max_iterations,
                     double cost) {
  if (iteration) iteration({"levenberg-marquardt", it, cost});
  if (progress) {
    ProgressEvent e;
    e.stage = "optimise";
    e.fraction = std::min(1.0, static_cast<double>(it) / max_iterations);
    char buf[128];
    std::snprintf(buf, sizeof buf, "iteration %d, cost %.6g", it, cost);
    e.message = buf;
    progress(e);
  }
}

class ProgressForwarder : public ceres::IterationCallback {
 public:
  ProgressForwarder(const ProgressCallback& cb, int max_iterations, const vical::IterationCallback& iteration,
                    const StopCheck& stop)
      : cb_(cb), max_(max_iterations), iteration_(iteration), stop_(stop) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    ReportIteration(cb_, iteration_, s.iteration, max_, s.cost);
    // Called on the solving thread, like StopAtEvaluation: the exception unwinds the same way.
    ThrowIfStopped(stop_, "during the optimisation (iteration " + std::to_string(s.iteration) + ")");
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const ProgressCallback& cb_;
  int max_;
  const vical::IterationCallback& iteration_;  // not ceres::IterationCallback, this class's base
  const StopCheck& stop_;
};

}  // namespace

namespace {

// Ceres' Levenberg-Marquardt with SPARSE_NORMAL_CHOLESKY: the path before the normal-equations
// solver, kept selectable (solver.backend: ceres) as the benchmarks' reference and for robust losses.
SolverSummary SolveWithCeres(EstimatorGraph* graph, const SolverOptions& options, const ProgressCallback& progress,
                             const IterationCallback& iteration) {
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

}  // namespace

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

InformationFactor::InformationFactor(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
InformationFactor::~InformationFactor() = default;
double InformationFactor::cost() const { return impl_->cost; }
int InformationFactor::Offset(const std::string& name) const {
  const auto it = impl_->blocks.find(name);
  return it == impl_->blocks.end() ? -1 : it->second.offset;
}
double InformationFactor::NewtonDecrement() const { return 0.5 * impl_->gradient.dot(impl_->Solve(impl_->gradient)); }

namespace {

// The covariance of the calibration variables from normal equations factorised (undamped) at the
// graph's current estimate; with `keep_factor` the factorisation moves into the result.
CovarianceResult CovarianceFrom(NormalEquations& ne, const EstimatorGraph& graph, bool keep_factor) {
  CovarianceResult res;
  const int n = ne.dim();
  int m = 0;
  for (const Variable& v : graph.variables()) {
    if (!v.calibration || !graph.IsFree(v)) continue;
    res.names.push_back(v.name);
    res.offsets[v.name] = m;
    res.tangent_sizes[v.name] = v.tangent_size();
    m += v.tangent_size();
  }
  // Columns of the calibration variables; their gradient.
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, m);
  res.gradient.resize(m);
  for (const NormalEquations::Block& b : ne.blocks()) {
    const Variable& v = *b.variable;
    if (!v.calibration) continue;
    const int c = res.offsets.at(v.name);
    for (int i = 0; i < b.tangent; ++i) E(b.offset + i, c + i) = 1.0;
    res.gradient.segment(c, b.tangent) = ne.gradient().segment(b.offset, b.tangent);
  }
  // E^T H^-1 E = Y^T Y with Y = L^-1 E: the forward solve alone.
  const Eigen::MatrixXd Y = ne.SolveL(E);
  res.joint = Y.transpose() * Y;
  if (keep_factor) {
    auto impl = std::make_unique<InformationFactor::Impl>();
    impl->L = ne.TakeFactor();
    impl->n = n;
    impl->num_calibration = m;
    impl->gradient = ne.gradient();
    impl->cost = ne.cost();
    impl->graph = &graph;
    impl->key = EstimateKey(graph);
    for (const NormalEquations::Block& nb : ne.blocks()) {
      const Variable& v = *nb.variable;
      InformationFactor::Impl::Block b;
      b.offset = nb.offset;
      b.tangent = nb.tangent;
      b.size = v.size;
      b.manifold = v.manifold;
      if (v.calibration) b.calibration_column = res.offsets.at(v.name);
      impl->blocks[v.name] = b;
    }
    res.factor = std::make_shared<const InformationFactor>(std::move(impl));
  }
  const auto fixed_norm = MakeFixedNormManifold();
  for (const Variable& v : graph.variables()) {
    if (!v.calibration || !graph.IsFree(v)) continue;
    const int o = res.offsets[v.name], t = v.tangent_size();
    Eigen::MatrixXd C = res.joint.block(o, o, t, t);
    if (v.manifold == ManifoldKind::kFixedNorm) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P(v.size, t);
      fixed_norm->PlusJacobian(v.data, P.data());
      C = P * C * P.transpose();
    }
    res.blocks[v.name] = C;
  }
  res.ok = true;
  return res;
}

constexpr char kNotPositiveDefinite[] =
    "the information matrix is not positive definite: some estimated parameters are not observable from this data";

}  // namespace

CovarianceResult ComputeCovariance(const EstimatorGraph& graph, bool keep_factor) {
  CovarianceResult res;
  NormalEquations ne(graph, 2);
  if (!ne.Linearize(&res.message)) return res;
  ThrowIfStopRequested("while computing the covariance");
  if (!ne.Factorize(0.0)) {
    res.message = kNotPositiveDefinite;
    return res;
  }
  ThrowIfStopRequested("while computing the covariance");
  return CovarianceFrom(ne, graph, keep_factor);
}

namespace {


// Levenberg-Marquardt on normal equations accumulated factor by factor (normal_equations.h). Each
// iteration linearises at the current estimate and solves (H + lambda D) dx = -g, D = diag(H). It
// converges at a linearisation where the undamped Gauss-Newton step predicts a decrease of at most
// function_tolerance x cost (the certificate CompleteFit asks of a refit), or where the gradient's
// largest entry is at most gradient_tolerance, or after an accepted step smaller than
// parameter_tolerance x |x|; the estimate then has an undamped factorisation, the covariance's.
// lambda starts at 1 / initial_trust_region_radius and, as in Ceres, is a multiple of diag(H):
// after a step that does at least 3/4 of what the model predicted it falls tenfold (to 0, pure
// Gauss-Newton, below its start), after one that does less than 1/4 it rises fourfold, and after a
// rejected step (no decrease, or a factor that cannot be evaluated there: a time offset outside its
// padding) tenfold, at least to 1e-4.
SolverSummary SolveWithNormalEquations(EstimatorGraph* graph, const SolverOptions& options, const ProgressCallback& progress,
                                       const IterationCallback& iteration, bool keep_factor,
                                       CovarianceResult* covariance) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const StopCheck stop = CurrentStopCheck();
  ThrowIfStopped(stop, "before the optimisation");
  NormalEquations ne(*graph, options.num_threads);
  SolverSummary out;
  out.linear_solver = "Levenberg-Marquardt on the normal equations (block Cholesky in place, AMD block order)";
  out.num_parameters = ne.dim();
  for (const Factor& f : graph->factors()) out.num_residuals += f.cost->num_residuals();
  auto seconds_since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  std::string error;
  auto linearize = [&]() {
    const auto t = Clock::now();
    const bool ok = ne.Linearize(&error);
    out.evaluator_s += seconds_since(t);
    return ok;
  };
  if (!linearize()) VICAL_THROW("optimisation failed: " << error << " (the initial estimate)");
  out.initial_cost = out.final_cost = ne.cost();
  ReportIteration(progress, iteration, 0, options.max_iterations, ne.cost());
  const double lambda_start = 1.0 / options.initial_trust_region_radius;
  constexpr double kRetryLambda = 1e-4;
  double lambda = lambda_start;
  bool small_step = false;
  bool undamped_rejected = false;  // the last step tried was undamped and rejected (estimate unchanged)
  int rejected_in_a_row = 0;
  for (;;) {
    ThrowIfStopped(stop, "during the optimisation (iteration " + std::to_string(out.iterations) + ")");
    // The factorisation is in place: after a rejected step or a failed factorisation, H is formed
    // again at the (restored) estimate.
    if (!ne.HoldsMatrix() && !linearize()) VICAL_THROW("optimisation failed: " << error);
    auto t = Clock::now();
    const bool factorised = ne.Factorize(lambda);
    if (!factorised) {
      out.linear_solver_s += seconds_since(t);
      if (lambda > 1e12) {
        out.termination = "FAILURE";
        out.message = kNotPositiveDefinite;
        break;
      }
      lambda = std::max(10 * lambda, kRetryLambda);
      continue;
    }
    const Eigen::VectorXd& g = ne.gradient();
    const Eigen::VectorXd dx = -ne.Solve(g);
    out.linear_solver_s += seconds_since(t);
    const double damped = lambda > 0 ? lambda * (dx.array().square() * ne.Damping().array()).sum() : 0.0;
    const double predicted = 0.5 * (-g.dot(dx) + damped);  // the model's decrease, g^T H^-1 g / 2 at lambda 0
    const double cost = ne.cost();
    if (lambda == 0) {
      char buf[200];
      if (predicted <= options.function_tolerance * cost) {
        std::snprintf(buf, sizeof buf, "the Gauss-Newton step predicts %.3g <= %.3g x cost", predicted,
                      options.function_tolerance);
      } else if (g.lpNorm<Eigen::Infinity>() <= options.gradient_tolerance) {
        std::snprintf(buf, sizeof buf, "gradient max norm %.3g <= %.3g", g.lpNorm<Eigen::Infinity>(),
                      options.gradient_tolerance);
      } else if (small_step) {
        std::snprintf(buf, sizeof buf, "the last step was at most %.3g x |x|", options.parameter_tolerance);
      } else {
        buf[0] = 0;
      }
      if (buf[0]) {
        out.converged = true;
        out.termination = "CONVERGENCE";
        out.message = buf;
        break;
      }
    } else if (predicted <= options.function_tolerance * cost) {
      if (!undamped_rejected) {
        lambda = 0;  // converged up to the damping: certify with the undamped step
        continue;
      }
      // The undamped step from this estimate predicted more but was rejected (its quadratic model
      // does not hold along a direction the data hardly determine), and a damped one predicts less
      // than the tolerance: no step gains more than the tolerance from here. The covariance needs the
      // undamped factorisation at this estimate.
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "the damped step predicts %.3g <= %.3g x cost after the Gauss-Newton step was rejected", predicted,
                    options.function_tolerance);
      out.converged = true;
      out.termination = "CONVERGENCE";
      out.message = buf;
      if (!linearize()) VICAL_THROW("optimisation failed: " << error);
      if (!ne.Factorize(0.0)) {
        out.converged = false;  // not positive definite: ComputeCovariance below says so
        out.termination = "NO_CONVERGENCE";
        out.message += "; the undamped information is not positive definite";
      }
      break;
    }
    if (out.iterations == options.max_iterations) {
      out.termination = "NO_CONVERGENCE";
      out.message = "maximum number of iterations reached";
      break;
    }
    ++out.iterations;
    ne.SaveEstimate();
    ne.ApplyStep(dx);
    t = Clock::now();
    double new_cost = 0;
    const bool evaluated = ne.EvaluateCost(&new_cost);
    out.evaluator_s += seconds_since(t);
    const double rho = evaluated && predicted > 0 ? (cost - new_cost) / predicted : -1.0;
    undamped_rejected = lambda == 0 && !(rho > 1e-3);
    if (rho > 1e-3) {
      small_step = dx.norm() <= options.parameter_tolerance * (ne.SavedNorm() + options.parameter_tolerance);
      if (!linearize()) VICAL_THROW("optimisation failed: " << error << " (iteration " << out.iterations << ")");
      out.final_cost = ne.cost();
      rejected_in_a_row = 0;
      if (rho > 0.75) {
        lambda /= 10;
        if (lambda < lambda_start) lambda = 0;
      } else if (rho < 0.25) {
        lambda = std::max(4 * lambda, kRetryLambda);
      }
    } else {
      ne.RestoreEstimate();
      lambda = std::max(10 * lambda, kRetryLambda);
      if (++rejected_in_a_row > 20) {
        out.termination = "NO_CONVERGENCE";
        out.message = "no step lowered the cost in 20 tries";
        break;
      }
    }
    if (options.verbose)
      std::printf("lm %3d  cost %.9e  lambda %.1e  predicted %.3e  rho %.3f  evaluations %.3f s  linear solver %.3f s\n",
                  out.iterations, ne.cost(), lambda, predicted, rho, out.evaluator_s, out.linear_solver_s);
    ReportIteration(progress, iteration, out.iterations, options.max_iterations, ne.cost());
  }
  out.wall_s = seconds_since(t0);
  if (options.verbose)
    std::printf("lm %s: %s; %d iterations, %.3f s (evaluations %.3f s, linear solver %.3f s)\n", out.termination.c_str(),
                out.message.c_str(), out.iterations, out.wall_s, out.evaluator_s, out.linear_solver_s);
  if (out.termination == "FAILURE") VICAL_THROW("optimisation failed: " << out.message);
  if (covariance) {
    if (out.converged) {
      const auto tc = Clock::now();
      *covariance = CovarianceFrom(ne, *graph, keep_factor);
      out.linear_solver_s += seconds_since(tc);
    } else {
      *covariance = ComputeCovariance(*graph, keep_factor);  // at the estimate it stopped at, as Ceres' path
    }
  }
  return out;
}

}  // namespace

void SolverOptions::Check() const {
  if (max_iterations < 1) VICAL_THROW("solver.max_iterations must be at least 1");
  if (num_threads < 1) VICAL_THROW("solver.num_threads must be at least 1");
  if (!(initial_trust_region_radius > 0)) VICAL_THROW("solver.initial_trust_region_radius must be positive");
  if (!(function_tolerance > 0) || !(gradient_tolerance > 0) || !(parameter_tolerance > 0))
    VICAL_THROW("solver tolerances must be positive");
}

SolverSummary Solve(EstimatorGraph* graph, const SolverOptions& options, const ProgressCallback& progress,
                    const IterationCallback& iteration, CovarianceResult* covariance, bool keep_factor) {
  options.Check();
  const bool robust = std::any_of(graph->factors().begin(), graph->factors().end(), [](const Factor& f) { return f.loss != nullptr; });
  if (options.backend == SolverBackend::kNormalEquations && !robust)
    return SolveWithNormalEquations(graph, options, progress, iteration, keep_factor, covariance);
  SolverSummary out = SolveWithCeres(graph, options, progress, iteration);
  if (covariance) *covariance = ComputeCovariance(*graph, keep_factor);
  return out;
}

}  // namespace vical

#include "core/solver/solver.h"

#include <ceres/ceres.h>

#include <Eigen/CholmodSupport>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <chrono>
#include <cstdio>
#include <algorithm>
#include <unordered_map>

#include "core/estimator/spline_factor.h"
#include "core/geometry/manifolds.h"
#include "core/util/error.h"

namespace vical {
namespace {

struct BuiltProblem {
  std::unique_ptr<ceres::Problem> problem;
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds;
  std::vector<ceres::ResidualBlockId> residual_ids;
};

BuiltProblem Build(const EstimatorGraph& graph) {
  BuiltProblem b;
  ceres::Problem::Options po;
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
  ProgressForwarder(const ProgressCallback& cb, int max_iterations) : cb_(cb), max_(max_iterations) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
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
};

}  // namespace

void SolverOptions::Check() const {
  if (max_iterations < 1) VICAL_THROW("solver.max_iterations must be at least 1");
  if (num_threads < 1) VICAL_THROW("solver.num_threads must be at least 1");
  if (!(initial_trust_region_radius > 0)) VICAL_THROW("solver.initial_trust_region_radius must be positive");
  if (!(function_tolerance > 0) || !(gradient_tolerance > 0) || !(parameter_tolerance > 0))
    VICAL_THROW("solver tolerances must be positive");
}

SolverSummary Solve(EstimatorGraph* graph, const SolverOptions& options,
                    const ProgressCallback& progress) {
  options.Check();
  BuiltProblem b = Build(*graph);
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
  ProgressForwarder forward(progress, options.max_iterations);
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
  out.num_parameters = s.num_effective_parameters;
  out.num_residuals = s.num_residuals;
  if (s.termination_type == ceres::FAILURE) VICAL_THROW("optimisation failed: " << s.message);
  return out;
}

std::vector<std::vector<double>> EvaluateResiduals(const EstimatorGraph& graph) {
  std::vector<std::vector<double>> out;
  out.reserve(graph.factors().size());
  std::vector<const double*> params;
  for (const Factor& f : graph.factors()) {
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

CovarianceResult ComputeCovariance(const EstimatorGraph& graph) {
  CovarianceResult res;
  BuiltProblem b = Build(graph);
  // Free parameter blocks in graph order; Ceres evaluates the Jacobian in their tangent spaces.
  ceres::Problem::EvaluateOptions eo;
  eo.apply_loss_function = true;
  eo.num_threads = 2;
  // Columns in time order (knots by the centre of their support, calibration parameters last):
  // H is then banded apart from the last rows and columns, and the natural ordering factors it
  // with little fill, without the cost of a fill-reducing analysis.
  std::unordered_map<const double*, int> offset;
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds(graph.variables().size());
  std::vector<size_t> order;
  for (size_t i = 0; i < graph.variables().size(); ++i) {
    const Variable& v = graph.variables()[i];
    if (v.manifold == ManifoldKind::kFixedNorm) manifolds[i] = MakeFixedNormManifold();
    if (graph.IsFree(v)) order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return graph.variables()[a].order_key < graph.variables()[b].order_key;
  });
  int n = 0;
  for (size_t i : order) {
    const Variable& v = graph.variables()[i];
    eo.parameter_blocks.push_back(v.data);
    offset[v.data] = n;
    n += v.tangent_size();
  }
  ceres::CRSMatrix crs;
  if (!b.problem->Evaluate(eo, nullptr, nullptr, nullptr, &crs)) {
    res.message = "the Jacobian could not be evaluated at the estimate";
    return res;
  }
  const Eigen::Map<const Eigen::SparseMatrix<double, Eigen::RowMajor>> J(
      crs.num_rows, crs.num_cols, static_cast<int>(crs.values.size()), crs.rows.data(), crs.cols.data(),
      crs.values.data());
  // CHOLMOD factors A A^T for an unsymmetric A (stype 0): with A = J^T that is H = J^T J,
  // without forming H explicitly.
  Eigen::SparseMatrix<double> Jt = J.transpose();  // column-major J^T, n x rows
  cholmod_common cc;
  cholmod_start(&cc);
  cc.nmethods = 1;
  cc.method[0].ordering = CHOLMOD_NATURAL;
  cholmod_sparse A = Eigen::viewAsCholmod(Jt);
  A.stype = 0;
  cholmod_factor* L = cholmod_analyze(&A, &cc);
  const bool factored = L && cholmod_factorize(&A, L, &cc) && L->minor == static_cast<size_t>(n);
  if (!factored) {
    if (L) cholmod_free_factor(&L, &cc);
    cholmod_finish(&cc);
    res.message = "the information matrix is not positive definite: some estimated parameters "
                  "are not observable from this data";
    return res;
  }
  // Columns of the calibration variables.
  int m = 0;
  for (const Variable& v : graph.variables()) {
    if (!v.calibration || !graph.IsFree(v)) continue;
    res.names.push_back(v.name);
    res.offsets[v.name] = m;
    m += v.tangent_size();
  }
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, m);
  for (const Variable& v : graph.variables()) {
    if (!v.calibration || !graph.IsFree(v)) continue;
    for (int i = 0; i < v.tangent_size(); ++i) E(offset[v.data] + i, res.offsets[v.name] + i) = 1.0;
  }
  cholmod_dense Ed = Eigen::viewAsCholmod(E);
  cholmod_dense* Xd = cholmod_solve(CHOLMOD_A, L, &Ed, &cc);
  const Eigen::Map<const Eigen::MatrixXd> X(static_cast<const double*>(Xd->x), n, m);
  res.joint = E.transpose() * X;
  cholmod_free_dense(&Xd, &cc);
  cholmod_free_factor(&L, &cc);
  cholmod_finish(&cc);
  for (size_t i = 0; i < graph.variables().size(); ++i) {
    const Variable& v = graph.variables()[i];
    if (!v.calibration || !graph.IsFree(v)) continue;
    const int o = res.offsets[v.name], t = v.tangent_size();
    Eigen::MatrixXd C = res.joint.block(o, o, t, t);
    if (v.manifold == ManifoldKind::kFixedNorm) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P(v.size, t);
      manifolds[i]->PlusJacobian(v.data, P.data());
      C = P * C * P.transpose();
    }
    res.blocks[v.name] = C;
  }
  res.ok = true;
  return res;
}

}  // namespace vical

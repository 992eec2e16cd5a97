#include "core/solver/solver.h"

#include <ceres/ceres.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <chrono>
#include <unordered_map>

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
    } else if (v.has_bounds) {
      p.SetParameterLowerBound(v.data, 0, v.lower);
      p.SetParameterUpperBound(v.data, 0, v.upper);
    }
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
    f.cost->Evaluate(params.data(), r.data(), nullptr);
    out.push_back(std::move(r));
  }
  return out;
}

CovarianceResult ComputeCovariance(const EstimatorGraph& graph) {
  CovarianceResult res;
  // Tangent offsets of free variables.
  std::unordered_map<const double*, int> offset, tangent;
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds(graph.variables().size());
  int n = 0;
  for (size_t i = 0; i < graph.variables().size(); ++i) {
    const Variable& v = graph.variables()[i];
    if (v.manifold == ManifoldKind::kRotation) manifolds[i] = MakeRotationManifold();
    if (v.manifold == ManifoldKind::kFixedNorm) manifolds[i] = MakeFixedNormManifold();
    if (!graph.IsFree(v)) continue;
    offset[v.data] = n;
    tangent[v.data] = v.tangent_size();
    n += v.tangent_size();
  }
  // Accumulate H = sum_f J_f^T J_f block by block (tangent Jacobians via the manifolds).
  using Key = uint64_t;
  std::unordered_map<Key, Eigen::MatrixXd> H_blocks;
  std::vector<const double*> params;
  for (const Factor& f : graph.factors()) {
    const int R = f.cost->num_residuals();
    const size_t nb = f.blocks.size();
    std::vector<std::vector<double>> jac(nb);
    std::vector<double*> jptr(nb, nullptr);
    for (size_t b = 0; b < nb; ++b) {
      if (!offset.count(f.blocks[b])) continue;
      jac[b].resize(static_cast<size_t>(R) * f.cost->parameter_block_sizes()[b]);
      jptr[b] = jac[b].data();
    }
    std::vector<double> r(R);
    params.assign(f.blocks.begin(), f.blocks.end());
    if (!f.cost->Evaluate(params.data(), r.data(), jptr.data())) {
      res.message = "a factor of kind '" + f.kind + "' could not be evaluated";
      return res;
    }
    std::vector<Eigen::MatrixXd> Jt(nb);
    for (size_t b = 0; b < nb; ++b) {
      if (!jptr[b]) continue;
      const int amb = f.cost->parameter_block_sizes()[b];
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(jptr[b], R, amb);
      const Variable* v = graph.FindByData(f.blocks[b]);
      const size_t vi = static_cast<size_t>(v - graph.variables().data());
      if (manifolds[vi]) {
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P(amb, tangent[f.blocks[b]]);
        manifolds[vi]->PlusJacobian(f.blocks[b], P.data());
        Jt[b] = J * P;
      } else {
        Jt[b] = J;
      }
    }
    for (size_t a = 0; a < nb; ++a) {
      if (!jptr[a]) continue;
      for (size_t b = a; b < nb; ++b) {
        if (!jptr[b]) continue;
        int oa = offset[f.blocks[a]], ob = offset[f.blocks[b]];
        Eigen::MatrixXd blk = Jt[a].transpose() * Jt[b];
        if (oa > ob) {
          std::swap(oa, ob);
          blk.transposeInPlace();
        }
        const Key key = (static_cast<Key>(oa) << 32) | static_cast<Key>(ob);
        auto it = H_blocks.find(key);
        if (it == H_blocks.end()) {
          H_blocks.emplace(key, std::move(blk));
        } else {
          it->second += blk;
        }
      }
    }
  }
  std::vector<Eigen::Triplet<double>> trip;
  for (const auto& [key, blk] : H_blocks) {
    const int oa = static_cast<int>(key >> 32), ob = static_cast<int>(key & 0xffffffffu);
    for (int i = 0; i < blk.rows(); ++i)
      for (int j = 0; j < blk.cols(); ++j) {
        if (oa == ob) {
          if (j >= i) trip.emplace_back(oa + i, ob + j, blk(i, j));
        } else {
          trip.emplace_back(oa + i, ob + j, blk(i, j));
        }
      }
  }
  Eigen::SparseMatrix<double> H(n, n);
  H.setFromTriplets(trip.begin(), trip.end());  // upper triangle
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Upper> llt(H);
  if (llt.info() != Eigen::Success) {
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
  const Eigen::MatrixXd X = llt.solve(E);
  res.joint = E.transpose() * X;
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

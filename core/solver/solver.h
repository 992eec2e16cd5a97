#pragma once
// The only code that includes Ceres' problem and solver headers. Minimises an EstimatorGraph's cost
// by Levenberg-Marquardt, by default on normal equations that vical accumulates factor by factor
// and factorises in place (normal_equations.h, block_cholesky.h: no Jacobian is stored), or through a
// ceres::Problem (solver.backend: ceres), and recovers the covariance of calibration parameters.
#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/estimator/graph.h"
#include "core/util/progress.h"

namespace vical {

enum class SolverBackend {
  kNormalEquations,  // "normal-equations": vical's Levenberg-Marquardt (Solve)
  kCeres,            // "ceres": Ceres' LEVENBERG_MARQUARDT with SPARSE_NORMAL_CHOLESKY (SuiteSparse)
};

struct SolverOptions {
  SolverBackend backend = SolverBackend::kNormalEquations;
  int max_iterations = 50;
  int num_threads = 2;
  double function_tolerance = 1e-8;   // relative cost change at convergence
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  // Levenberg-Marquardt starts with damping diag(J^T J) / initial_trust_region_radius. The problem
  // is well posed but badly conditioned (biases, gravity and orientation correlate), so a small
  // initial radius costs many iterations; 1e9 starts close to Gauss-Newton.
  double initial_trust_region_radius = 1e9;
  bool verbose = false;               // print Ceres' per-iteration log
  void Check() const;
};

struct CovarianceResult;

struct SolverSummary {
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;  // 1/2 sum of squared whitened residuals
  bool converged = false;
  std::string termination;     // "CONVERGENCE", "NO_CONVERGENCE", "FAILURE", ...
  std::string message;
  std::string linear_solver;   // e.g. "SPARSE_NORMAL_CHOLESKY (SUITE_SPARSE)"
  double wall_s = 0, evaluator_s = 0, linear_solver_s = 0;
  int num_parameters = 0;  // estimated parameters (tangent dimensions of the free blocks)
  int num_residuals = 0;   // rows Ceres sees (compressed factors count C+1)
};

// Levenberg-Marquardt. `iteration` sees every iteration's cost. The thread's stop check
// (ScopedStopCheck, core/util/progress.h) is read before every evaluation and after every
// iteration; once true the solve ends with vical::Stopped.
// The normal-equations backend (normal_equations.h, the default; graphs with a robust loss go to
// Ceres) converges at a linearisation whose undamped Gauss-Newton step predicts a decrease of at
// most function_tolerance x cost (or by the gradient and parameter tolerances, see solver.cc), so
// the estimate it returns carries its own factorised information matrix: with `covariance` the
// covariance is computed from it (ComputeCovariance's result, `keep_factor` as there) without a
// new factorisation. The Ceres backend, or a solve that does not converge, computes it anew.
SolverSummary Solve(EstimatorGraph* graph, const SolverOptions& options, const ProgressCallback& progress,
                    const IterationCallback& iteration = {}, CovarianceResult* covariance = nullptr,
                    bool keep_factor = false);

// Evaluates every factor at the current parameters: whitened residuals per factor, in graph order.
// With `only_kind`, only the factors of that kind are evaluated (the others' vectors stay empty).
std::vector<std::vector<double>> EvaluateResiduals(const EstimatorGraph& graph, const std::string& only_kind = "");

// The Gauss-Newton information matrix H = J^T J of a graph's free variables at one estimate, in
// their tangent coordinates, factorised by the block Cholesky (block_cholesky.h) and kept, with the
// columns of H^-1 that belong to the calibration variables. Made by ComputeCovariance with
// keep_factor; SolveWithFixedInformation (fixed_information.h) uses it. Variables are identified by
// name, so the factor of a larger model serves any submodel whose variables it contains. It also
// keeps the solver's last linearisation (see fixed_information.h), hence mutable state.
class InformationFactor {
 public:
  struct Impl;
  explicit InformationFactor(std::unique_ptr<Impl> impl);
  ~InformationFactor();
  InformationFactor(const InformationFactor&) = delete;
  InformationFactor& operator=(const InformationFactor&) = delete;
  // The cost 1/2 |r|^2 at the estimate where H was formed, and the decrease of it that one
  // Gauss-Newton step from there predicts, g^T H^-1 g / 2 (all of H's variables free): at most the
  // solver's tolerance times the cost at a converged estimate.
  double cost() const;
  double NewtonDecrement() const;
  // Where a free variable's tangent coordinates start in H's coordinates; -1 if it is not one.
  int Offset(const std::string& name) const;
  // Not for concurrent use: the columns of H^-1 for the calibration variables are made on first use.
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Marginal covariance of the calibration variables (Variable::calibration), from the
// Gauss-Newton information matrix H = J^T J of the whitened problem at the current estimate:
// Sigma = (H^-1) restricted to these variables. Rotations are in their tangent space
// (radians, left perturbation); fixed-norm vectors are mapped back to ambient coordinates.
struct CovarianceResult {
  bool ok = false;
  std::string message;
  std::vector<std::string> names;          // calibration variables, in order
  std::map<std::string, Eigen::MatrixXd> blocks;  // marginal covariance per variable
  Eigen::MatrixXd joint;                   // joint covariance, tangent coordinates
  std::map<std::string, int> offsets;      // offset of each variable in `joint`
  std::map<std::string, int> tangent_sizes;  // its number of coordinates in `joint`
  // Gradient of the cost (J^T r of the whitened problem) with respect to the calibration
  // variables, in the coordinates of `joint`: zero at an optimum for the free variables of the
  // fitted model; the score test of a candidate effect reads it for the candidate's parameters.
  Eigen::VectorXd gradient;
  // The factorised information matrix itself, when ComputeCovariance was asked to keep it.
  std::shared_ptr<const InformationFactor> factor;
};
// With `keep_factor`, the result holds the factorisation (result.factor) for later solves.
CovarianceResult ComputeCovariance(const EstimatorGraph& graph, bool keep_factor = false);

// The covariance of `graph`'s free calibration variables from the joint covariance of a larger
// model on the same data (`joint`, e.g. with more effects free), holding the variables of `joint`
// that are not free in `graph` at their values: C_aa - C_ab C_bb^-1 C_ba. Exact when both are
// linearised at the same estimate; a first-order approximation near it. No gradient.
CovarianceResult ConditionalCovariance(const CovarianceResult& joint, const EstimatorGraph& graph);

// Gradient of the cost (J^T r of the whitened problem) with respect to the named variables, in their
// tangent coordinates (as in CovarianceResult::gradient), without forming the information matrix.
// Throws vical::Error for a name that is not a variable of the graph.
std::map<std::string, Eigen::VectorXd> ComputeGradient(const EstimatorGraph& graph,
                                                       const std::vector<std::string>& variables);

// The same marginals from ceres::Covariance (SPARSE_QR): slower, kept as the reference the
// covariance test compares against. Fills `blocks` and `names` only.
CovarianceResult ComputeCovarianceReference(const EstimatorGraph& graph);

}  // namespace vical

#pragma once
// Refits without a new factorisation. Model discovery refits nested models of one dataset again and
// again; the information matrix of the largest of them, factorised once for the score tests, serves
// every refit as the preconditioner of a Gauss-Newton solve (conjugate gradients on the current
// Jacobians), so that a refit costs a few evaluations of the factors instead of a sparse Cholesky
// factorisation per iteration.
#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "core/estimator/graph.h"
#include "core/solver/solver.h"

namespace vical {

struct FixedInformationOptions {
  int max_iterations = 30;
  double function_tolerance = 1e-8;  // see SolveWithFixedInformation
  // Conjugate gradients stop when the preconditioned residual's squared norm fell by this factor.
  double inner_tolerance = 1e-4;
  int num_threads = 2;
  IterationCallback iteration;  // every accepted step's cost (the thread's stop check is read at every step)
  void Check() const;
  // The profile solver's iteration limit, tolerance and threads.
  static FixedInformationOptions From(const SolverOptions& solver);
};

// Minimises the cost of `graph` over its free variables except `held` by Gauss-Newton iterations.
// `factor` is the information matrix H0 of this graph or of a larger model on the same data
// (ComputeCovariance with keep_factor) at some nearby estimate; its variables that are held here
// (named in `held`, or not free in `graph`) must be calibration variables. Let S be the variables
// that move. Each iteration solves H_SS dx = -g_S, H = J^T J at the current estimate, by conjugate
// gradients preconditioned with (H0_SS)^-1, which follows from the factor of the whole H0 without a
// new factorisation: (H0_SS)^-1 b = [H0^-1 b]_S - (H0^-1)_SR ((H0^-1)_RR)^-1 [H0^-1 b]_R (b zero on
// R, the held variables). Where H0 was formed at this estimate one conjugate-gradient iteration
// solves it; elsewhere H - H0 is small or of low rank (e.g. the weakly determined knots at the
// spline's ends, whose information moves with the time offset) and a few more do.
// Stops (converged) when the decrease that the next step predicts, -g^T dx / 2, is at most
// function_tolerance times the cost; the step is then not taken. A step that does not lower the
// cost is halved up to four times; after that (or at max_iterations, or if the graph has a free
// variable the factor lacks, or a robust loss) it returns with converged == false and the estimate
// at its lowest cost so far. `iterations` counts accepted steps. The last linearisation is kept with
// the factor (see CachedGradient) and starts the next run on the same graph at the same estimate.
SolverSummary SolveWithFixedInformation(EstimatorGraph* graph, const InformationFactor& factor,
                                        const std::vector<std::string>& held, const FixedInformationOptions& options);

// The gradient of `graph`'s cost with respect to the named variables (tangent coordinates, as
// ComputeGradient) from the linearisation the last SolveWithFixedInformation with `factor` kept,
// if that was of this graph at exactly its current estimate and covers the names; else false.
bool CachedGradient(const InformationFactor& factor, const EstimatorGraph& graph, const std::vector<std::string>& names,
                    std::map<std::string, Eigen::VectorXd>* gradient);

// The full gradient of `graph`'s cost in the factor's coordinates (zero on variables not free in
// `graph`): from the kept linearisation if it is of this graph at exactly its current estimate, else
// evaluated (every factor, once).
Eigen::VectorXd FactorGradient(const InformationFactor& factor, const EstimatorGraph& graph);

// The decrease of the cost that one Gauss-Newton step over the factor's variables other than a
// held set R (the set A) predicts with the factor's matrix H0, for the gradient g in the factor's
// coordinates: g_A^T (H0_AA)^-1 g_A / 2, for many held sets from one solve. With x = H0^-1 g,
// w = E^T x and C = E^T H0^-1 E (E: the calibration variables' columns; C from the kept columns
// H0^-1 E), holding R leaves g^T x - w_R^T C_RR^-1 w_R, and the step's calibration coordinates
// are -(w - C_.R C_RR^-1 w_R) (zero on R). Held variables must be calibration variables.
class DecreasePredictor {
 public:
  DecreasePredictor(const InformationFactor& factor, const Eigen::VectorXd& g);
  // `step`, if given: the step of every calibration variable, by name.
  double Decrease(const std::vector<std::string>& held, std::map<std::string, Eigen::VectorXd>* step = nullptr) const;

 private:
  std::map<std::string, std::pair<int, int>> calibration_;  // name -> (first coordinate in w and C, size)
  double g_x_ = 0;
  Eigen::VectorXd w_;
  Eigen::MatrixXd C_;
};

// Parameter constancy over parts of the data: a score (Lagrange-multiplier) test, in the manner of
// Chow's test, that the variables `tested` take the same values in every part, at a fit of `graph`.
// Each factor belongs to one part (`part`: 0..num_parts-1; -1 or 0: the reference part). The
// alternative gives parts j >= 1 their own values beta + delta_j in the factors of that part. One
// Gauss-Newton step on (the model's moving variables, delta) from delta = 0 predicts the decrease
// T / 2 with
//   T = u^T M^-1 u,  M = H_dd - H_dS (H_SS)^-1 H_Sd,  u = g_d - H_dS (H_SS)^-1 g_S,
// H the information and g the gradient at the fit, S the model's moving variables (H_SS from the
// kept factor `factor` of this or a larger model, as SolveWithFixedInformation uses it; `held` as
// there); u takes out the model's own remaining gradient (zero at an exact optimum). Under
// constancy and a correct noise model T is chi-square with (num_parts - 1) x dim(tested) degrees
// of freedom (fewer where the parts do not determine some combination separately: M's
// pseudo-inverse drops it). The step's delta_j estimate each part's difference from part 0.
struct SplitTest {
  std::vector<std::string> tested;  // free variables of the graph (tangent coordinates)
  std::vector<int> part;            // per factor of the graph
  int num_parts = 2;
};
struct SplitTestResult {
  bool ok = false;
  std::string message;  // why not, if !ok
  int dof = 0;
  double statistic = 0;  // T (its p-value: Log10ChiSquareSurvival in core/diagnostics)
  std::vector<Eigen::VectorXd> difference, sigma;  // per part j >= 1: delta_j and its sigma
};
// All tests from one linearisation of the graph.
std::vector<SplitTestResult> SplitScoreTests(const EstimatorGraph& graph, const InformationFactor& factor,
                                             const std::vector<std::string>& held, const std::vector<SplitTest>& tests,
                                             int num_threads);

// How many of each factor kind's residual components are left free by the fit: the redundancy
// n_k - tr(H^-1 H_k) of variance-component estimation (Foerstner), H the information of `graph`'s
// free variables (the factor: ComputeCovariance with keep_factor, at this estimate), H_k = J_k^T J_k
// the part of it from the factors of kind k, n_k their residual components (num_measurements x
// measurement_dim). The spline, the biases and the calibration absorb tr(H^-1 H_k) of kind k's
// noise; sum_k r_k^T r_k / redundancy_k estimates the kind's noise variance in units of its sigma.
// The traces by Hutchinson's estimator with `probes` Rademacher vectors (a fixed seed; the standard
// error is returned too).
struct KindRedundancy {
  double components = 0;    // n_k
  double absorbed = 0;      // tr(H^-1 H_k)
  double absorbed_se = 0;   // its standard error
  double squared_sum = 0;   // r_k^T r_k at the estimate (whitened)
};
std::map<std::string, KindRedundancy> ResidualRedundancy(const EstimatorGraph& graph, const InformationFactor& factor,
                                                        int probes, int num_threads);

// The cluster-robust ("sandwich") covariance of the calibration variables at the estimate where
// `factor` was formed (ComputeCovariance with keep_factor, of this graph at its current estimate).
// The measurement factors are grouped into clusters by time: every factor its own cluster with
// `window_ns` 0, else those with the same floor(t_ns / window_ns); priors (measurement_dim 0) carry
// no noise and belong to none. With X = H^-1 E (E the calibration variables' columns), H_c = J_c^T J_c
// and g_c = J_c^T r_c cluster c's information and gradient,
//   C = sum_c s_c s_c^T + sum_c (H_c X)^T H^-1 (H_c X),   s_c = X^T g_c.
// The first sum is the sandwich H^-1 B H^-1 with B the scatter of the clusters' scores. At a fit
// the residuals are r = (I - P) e, P = J H^-1 J^T: the fit has absorbed part of each cluster's
// noise, so that where the noise model is right E[s_c s_c^T] = X^T H_c X - (H_c X)^T H^-1 (H_c X);
// the second sum puts that part back, and for a linear problem E[C] = X^T H X = E^T H^-1 E, the
// model's covariance, exactly. (The spline's knots absorb much of the residuals near them: without
// it the clustered sigma of a lever arm fell to 0.6 of the model's on correct noise.) Where a misfit
// that the noise model does not know is alike within a cluster (an edge rendered a little wrong in
// every pixel of a frame, the neighbouring frames of one view), the clusters' scores scatter more
// than H says and C shows it. The absorbed part costs one forward substitution with m columns per
// cluster: windows of a frame period rather than single factors for graphs with many IMU samples.
// Coordinates are those of the factor's calibration columns (CovarianceResult::offsets).
struct ClusteredCovarianceResult {
  Eigen::MatrixXd joint;     // C
  Eigen::MatrixXd scores;    // its first sum alone (the plain sandwich)
  int clusters = 0;
};
ClusteredCovarianceResult ClusteredCovariance(const EstimatorGraph& graph, const InformationFactor& factor,
                                              int64_t window_ns, int num_threads);

}  // namespace vical

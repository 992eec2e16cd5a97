#pragma once
// The Gauss-Newton normal equations of a graph, accumulated factor by factor: H = J^T J and
// g = J^T r of the whitened problem in the tangent coordinates of the free variables, without ever
// storing J. H is kept as its upper block triangle (dense blocks, column-compressed) in time order
// and factorised by CHOLMOD (supernodal, AMD ordering, the symbolic analysis done once). Internal
// to core/solver: the Levenberg-Marquardt solver (solver.cc) iterates on it and hands its last
// factorisation to the covariance.
#include <ceres/manifold.h>

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/estimator/graph.h"
#include "core/solver/information_factor_impl.h"

namespace vical {

class NormalEquations {
 public:
  // A free variable: a block of H.
  struct Block {
    const Variable* variable = nullptr;
    int offset = 0;   // its first coordinate in H
    int tangent = 0;  // its number of coordinates
    const ceres::Manifold* manifold = nullptr;  // null: Euclidean
  };

  // The free variables of `graph` in elimination order (Variable::order_key, then graph order)
  // and the block structure of H from the factors. Throws vical::Error for a factor with a robust
  // loss (not modelled here; the Ceres path handles it). `num_threads` evaluate factors.
  NormalEquations(const EstimatorGraph& graph, int num_threads);
  ~NormalEquations();
  NormalEquations(const NormalEquations&) = delete;
  NormalEquations& operator=(const NormalEquations&) = delete;

  int dim() const;
  const std::vector<Block>& blocks() const;
  // The block of a free variable's data, -1 for anything else.
  int BlockOf(const double* data) const;

  // H, g and the cost 1/2 |r|^2 at the graph's current estimate (every factor, whatever it
  // touches, counts in the cost). False, with `error` naming the factor's kind, if a factor cannot
  // be evaluated there. Deterministic for a given number of threads: every thread accumulates a
  // contiguous part of the factors in time order, and the columns that several threads touch are
  // summed in thread order.
  bool Linearize(std::string* error);
  double cost() const;
  const Eigen::VectorXd& gradient() const;
  // The cost alone at the current estimate; false if a factor cannot be evaluated.
  bool EvaluateCost(double* cost) const;

  // Factorises H + lambda D, D = diag(H) (each entry at least 1e-6, as Ceres' Levenberg-Marquardt
  // floors it); lambda 0 is H itself. False if that matrix is not positive definite. Requires a
  // Linearize since the last ReleaseMatrix.
  bool Factorize(double lambda);
  // D's entries (diag(H) floored) and the products with the current factor.
  Eigen::VectorXd Damping() const;
  Eigen::VectorXd Solve(const Eigen::VectorXd& b) const;
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& B) const;

  // The estimate of the free variables: keep a copy, set it to the kept copy (+) dx (manifold Plus
  // per block), go back to the kept copy.
  void SaveEstimate();
  void ApplyStep(const Eigen::VectorXd& dx);
  void RestoreEstimate();
  // max_i |dx_i| against the kept estimate's norm, for Ceres' parameter tolerance: |dx| and |x|.
  double SavedNorm() const;

  // Frees H (the factor stays); Linearize makes it again.
  void ReleaseMatrix();
  // The factorisation (with its CHOLMOD workspace) for an InformationFactor; afterwards this
  // object can no longer factorise or solve.
  std::unique_ptr<InformationFactor::Impl> TakeFactor();

  // Bytes held by H, the factor and the evaluation buffers (for the memory accounting in notes
  // and benchmarks).
  size_t MatrixBytes() const;
  size_t FactorBytes() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace vical

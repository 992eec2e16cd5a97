#pragma once
// The Gauss-Newton normal equations of a graph, accumulated factor by factor: H = J^T J and
// g = J^T r of the whitened problem in the tangent coordinates of the free variables, without ever
// storing J. H is kept as its lower block triangle (dense blocks) in a fill-reducing block order,
// in the storage of its Cholesky factor, which factorises it in place (block_cholesky.h). Internal
// to core/solver: the Levenberg-Marquardt solver (solver.cc) iterates on it and hands its last
// factorisation to the covariance.
#include <ceres/manifold.h>

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/estimator/graph.h"
#include "core/solver/block_cholesky.h"
#include "core/solver/information_factor_impl.h"

namespace vical {

// Evaluates every factor of a graph with its Jacobian in the tangent coordinates of the graph's
// free variables (in the fill-reducing order of H's blocks, see OrderForFactorisation), on
// threads that each take a contiguous part of the factors in time order, and hands each linearised factor to a
// visitor; nothing is kept. The normal equations, the noise levels' traces and anything else that
// needs J only as products per factor are built on it.
class FactorEvaluator {
 public:
  // A free variable: `offset` its first coordinate among all free variables' tangent coordinates.
  struct Block {
    const Variable* variable = nullptr;
    int offset = 0, tangent = 0;
    const ceres::Manifold* manifold = nullptr;  // null: Euclidean
  };
  // One factor at the current estimate: whitened residuals r (rows) and J = dr/dx (rows x cols,
  // row-major) over its free parameter blocks, in the factor's parameter order: block[i] of the
  // evaluator's blocks occupies columns column[i] .. column[i] + its tangent size.
  struct Linearized {
    size_t factor = 0;
    int rows = 0, cols = 0;
    const double* r = nullptr;
    const double* J = nullptr;
    const int* block = nullptr;
    const int* column = nullptr;
    int num_blocks = 0;
  };
  using Visitor = std::function<void(int part, const Linearized&)>;

  FactorEvaluator(const EstimatorGraph& graph, int num_threads);
  ~FactorEvaluator();
  FactorEvaluator(const FactorEvaluator&) = delete;
  FactorEvaluator& operator=(const FactorEvaluator&) = delete;

  const EstimatorGraph& graph() const { return *graph_; }
  int dim() const { return n_; }
  const std::vector<Block>& blocks() const { return blocks_; }
  // The H blocks of factor f's parameters (-1: not free), in its parameter order.
  const int* ParamBlocks(size_t f) const { return param_block_.data() + first_param_[f]; }
  int num_parts() const { return static_cast<int>(parts_.size()); }
  const std::vector<size_t>& part(int t) const { return parts_[t]; }

  // Calls visit(part, factor) for every factor (those without a free variable too, with cols 0),
  // part by part on its own thread, each part's factors in time order. False, with `error` naming
  // the kind, if a factor cannot be evaluated; the thread's stop check is read every 1024 factors
  // (vical::Stopped).
  bool ForEach(const Visitor& visit, std::string* error) const;
  // The cost 1/2 |r|^2 alone; false if a factor cannot be evaluated or the cost is not finite.
  bool EvaluateCost(double* cost) const;

 private:
  void OrderForFactorisation();

  const EstimatorGraph* graph_;
  int num_threads_;
  int n_ = 0;
  std::vector<Block> blocks_;
  std::vector<std::unique_ptr<ceres::Manifold>> manifolds_;
  std::vector<size_t> first_param_;  // per factor into param_block_; first_param_[f + 1] ends it
  std::vector<int> param_block_;
  std::vector<std::vector<size_t>> parts_;
};

class NormalEquations {
 public:
  using Block = FactorEvaluator::Block;  // a free variable: a block of H

  // The free variables of `graph` (FactorEvaluator's blocks) and the block structure of H from
  // the factors. Throws vical::Error for a factor with a robust
  // loss (not modelled here; the Ceres path handles it). `num_threads` evaluate factors.
  NormalEquations(const EstimatorGraph& graph, int num_threads);
  ~NormalEquations();
  NormalEquations(const NormalEquations&) = delete;
  NormalEquations& operator=(const NormalEquations&) = delete;

  int dim() const;
  const std::vector<Block>& blocks() const;

  // H, g and the cost 1/2 |r|^2 at the graph's current estimate (every factor, whatever it
  // touches, counts in the cost). H is J^T J, plus, for a variable whose entries enter squared
  // (Variable::squared, W = w^2), the size of the curvature the square adds, |2 dC/dW| =
  // |g_i / w_i|, on each entry's diagonal. Near w = 0, J^T J for w is about 0 and its step large
  // and meaningless (the direct error's joint fits rejected every step there): where dC/dW > 0
  // (a kernel weight the images want negative) the added term is the true curvature and the step
  // Newton's, which takes w towards 0; where dC/dW < 0 the square makes w = 0 a maximum along w,
  // and the term's size (as saddle-free Newton takes it) turns the step into one that at most
  // doubles w, until J^T J takes over. Where g_i = 0 (an optimum inside W > 0) H is J^T J; a
  // weight that ends at the edge (w ~ 0) keeps its positive term, so the covariance holds it as
  // determined by that curvature instead of failing as singular. (The Ceres backend, solver
  // backend "ceres", has only J^T J.) False, with `error` naming the factor's kind, if a factor
  // cannot be evaluated there. Deterministic for a given number of threads: every thread accumulates a
  // contiguous part of the factors in time order, and the columns that several threads touch are
  // summed in thread order.
  bool Linearize(std::string* error);
  double cost() const;
  const Eigen::VectorXd& gradient() const;
  // The cost alone at the current estimate; false if a factor cannot be evaluated.
  bool EvaluateCost(double* cost) const;

  // Factorises H + lambda D, D = diag(H) (each entry at least 1e-6, as Ceres' Levenberg-Marquardt
  // floors it); lambda 0 is H itself. In place: H is used up, and the next factorisation needs a
  // Linearize first (HoldsMatrix). False if that matrix is not positive definite.
  bool Factorize(double lambda);
  bool HoldsMatrix() const;
  // D's entries (diag(H) floored, from the last Linearize) and the products with the factor.
  Eigen::VectorXd Damping() const;
  Eigen::VectorXd Solve(const Eigen::VectorXd& b) const;
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& B) const;
  // L^-1 B for the Cholesky factor H = L L^T (in H's order).
  Eigen::MatrixXd SolveL(const Eigen::MatrixXd& B) const;

  // The estimate of the free variables: keep a copy, set it to the kept copy (+) dx (manifold Plus
  // per block), go back to the kept copy.
  void SaveEstimate();
  void ApplyStep(const Eigen::VectorXd& dx);
  void RestoreEstimate();
  // The kept estimate's norm, for Ceres-style parameter tolerance |dx| <= tol (|x| + tol).
  double SavedNorm() const;

  // The factorisation, for an InformationFactor; afterwards this object can no longer linearise
  // or solve.
  std::unique_ptr<BlockCholesky> TakeFactor();

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace vical

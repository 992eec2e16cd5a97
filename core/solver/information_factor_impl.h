#pragma once
// InformationFactor's representation, shared by the covariance (solver.cc), which makes it, and
// the fixed-information solver (fixed_information.cc), which uses it. Internal to core/solver.
#include <Eigen/Core>
#include <memory>
#include <set>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/solver/block_cholesky.h"
#include "core/solver/solver.h"
#include "core/util/error.h"

namespace vical {

// A linearisation of a graph made by SolveWithFixedInformation: every factor's Jacobian blocks
// with respect to the variables of the factor that the graph has free, in tangent coordinates, in
// the order of a layout that depends only on the graph and the factor.
struct Linearization {
  std::vector<double> J;
  std::vector<double> r;     // every factor's residuals, in factor order, when asked for
  double cost = 0;           // 1/2 |r|^2
  Eigen::VectorXd gradient;  // J^T r in the factor's coordinates
};

// Every variable's values, then its free flag: what identifies the estimate of a graph at which a
// factor or a linearisation was made.
inline std::vector<double> EstimateKey(const EstimatorGraph& graph) {
  std::vector<double> key;
  for (const Variable& v : graph.variables()) key.insert(key.end(), v.data, v.data + v.size);
  for (const Variable& v : graph.variables()) key.push_back(graph.IsFree(v) ? 1.0 : 0.0);
  return key;
}

struct InformationFactor::Impl {
  struct Block {
    int offset = 0, tangent = 0, size = 0;
    ManifoldKind manifold = ManifoldKind::kEuclidean;
    int calibration_column = -1;  // its first column in X, -1 if not a calibration variable
  };
  std::unique_ptr<BlockCholesky> L;  // H = L L^T
  int n = 0;
  std::unordered_map<std::string, Block> blocks;  // every free variable, by name
  int num_calibration = 0;  // m: the calibration variables' coordinates (CovarianceResult::offsets)
  Eigen::VectorXd gradient;  // J^T r at the estimate where H was formed
  double cost = 0;           // 1/2 |r|^2 there
  const EstimatorGraph* graph = nullptr;  // the graph and estimate it was formed at
  std::vector<double> key;

  // The last linearisation SolveWithFixedInformation made with this factor, and the graph and
  // estimate it belongs to: the next run on the same graph at the same estimate (the next refit,
  // the next score tests) starts from it instead of evaluating every factor again. Its Jacobian
  // buffer and a spare one (tens of MB) are also reused rather than mapped afresh by every run.
  struct Kept {
    const EstimatorGraph* graph = nullptr;
    std::vector<double> values;  // every variable's values, then its free flag, when it was made
    std::set<std::string> covered;  // the graph's free variables in the factor: their gradient is in lin
    Linearization lin;
    std::vector<double> spare;
  };
  mutable Kept kept;
  mutable Eigen::MatrixXd X;  // CalibrationColumns

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  // H^-1 E, E the columns of the calibration variables (n x m), made on first use (the score tests
  // and refits of discovery need it; a calibration does not).
  const Eigen::MatrixXd& CalibrationColumns() const {
    if (X.cols() != num_calibration || X.rows() != n) {
      Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, num_calibration);
      for (const auto& [name, b] : blocks)
        if (b.calibration_column >= 0)
          for (int i = 0; i < b.tangent; ++i) E(b.offset + i, b.calibration_column + i) = 1.0;
      X = L->Solve(E);
    }
    return X;
  }

  // H^-1 b.
  Eigen::VectorXd Solve(const Eigen::VectorXd& b) const { return L->Solve(b); }
  // H^-1 B, all columns in one pass over the factor.
  Eigen::MatrixXd SolveMany(const Eigen::MatrixXd& B) const { return L->Solve(B); }
  // L^-1 B (so that B^T H^-1 B = |L^-1 B|^2: the forward substitution alone).
  Eigen::MatrixXd SolveLower(const Eigen::MatrixXd& B) const { return L->SolveL(B); }
};

}  // namespace vical

#pragma once
// Cholesky factorisation H = L L^T of a symmetric positive definite matrix with dense blocks, in
// place: the lower block triangle of H is assembled into the storage of L (its block structure with
// the fill already included), so that H and L are never held at once. Internal to core/solver:
// the normal equations (normal_equations.h) accumulate into it; the information factor solves
// with it.
//
// Storage: column block c (blocks in elimination order, sizes t_c) keeps the row blocks
// rows(c) = {c, r1 < r2 < ...} of L's column c as one dense column-major panel of height
// h_c = sum of their sizes and width t_c; the diagonal block is its top t_c x t_c (only its lower
// triangle is read). The factorisation is right-looking over the block elimination tree: once
// column c is final, W = P P^T of its sub-diagonal panel P is subtracted from the columns its row
// blocks name — one dense product per column block instead of one per pair of scalars.
#include <Eigen/Core>
#include <cstddef>
#include <vector>

namespace vical {

class BlockCholesky {
 public:
  // `sizes`: per block its number of coordinates; `rows_of_H[c]`: the row blocks r >= c in which
  // column block c of H has entries (any order, c itself included or not). Computes L's structure.
  BlockCholesky(std::vector<int> sizes, const std::vector<std::vector<int>>& rows_of_H);

  int dim() const { return n_; }
  int num_blocks() const { return static_cast<int>(size_.size()); }
  int offset(int b) const { return offset_[b]; }
  int size(int b) const { return size_[b]; }
  int height(int c) const { return height_[c]; }  // leading dimension of column block c's panel
  // The row blocks of L's column c (sorted, c first).
  const std::vector<int>& rows(int c) const { return rows_[c]; }
  // Where row block r starts within column block c's panel; r must be one of rows(c).
  int Position(int r, int c) const;
  // Column block c's panel in `values` (this object's or a same-sized buffer).
  size_t PanelStart(int c) const { return panel_[c]; }

  // The values: H's lower block triangle before Factorize, L's after.
  double* values() { return values_.data(); }
  const double* values() const { return values_.data(); }
  void SetZero();   // allocates the values
  // The coordinate i's diagonal entry.
  double& Diagonal(int i) { return values_[diagonal_[i]]; }

  // In place; false if the matrix is not positive definite (the values are then undefined).
  bool Factorize();
  bool factorised() const { return factorised_; }
  // With the factor: X = H^-1 B, and Y = L^-1 B (B: dim() x k). Many right-hand sides are split
  // into contiguous groups of columns substituted on up to num_threads() threads (a split fixed by
  // k and the thread count: the results do not depend on the timing).
  Eigen::MatrixXd Solve(const Eigen::MatrixXd& B) const;
  Eigen::MatrixXd SolveL(const Eigen::MatrixXd& B) const;
  void set_num_threads(int n) { num_threads_ = n < 1 ? 1 : n; }
  int num_threads() const { return num_threads_; }

 private:
  using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  void Forward(RowMajorMatrix* X) const;   // X <- L^-1 X
  void Backward(RowMajorMatrix* X) const;  // X <- L^-T X
  // X = L^-1 B (backward too: L^-T L^-1 B), its column groups on threads.
  Eigen::MatrixXd Substitute(const Eigen::MatrixXd& B, bool backward) const;

  std::vector<int> size_, offset_;
  std::vector<std::vector<int>> rows_;        // per column block: its row blocks, sorted
  std::vector<std::vector<int>> row_offset_;  // per column block and row block: its first row in the panel
  std::vector<int> height_;
  std::vector<size_t> panel_;
  std::vector<size_t> diagonal_;  // per coordinate
  size_t num_values_ = 0;
  std::vector<double> values_;
  int n_ = 0;
  bool factorised_ = false;
  int num_threads_ = 1;
};

}  // namespace vical

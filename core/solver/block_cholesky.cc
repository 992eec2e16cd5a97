#include "core/solver/block_cholesky.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "core/util/error.h"

namespace vical {

using Panel = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
using ConstPanel = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

BlockCholesky::BlockCholesky(std::vector<int> sizes, const std::vector<std::vector<int>>& rows_of_H)
    : size_(std::move(sizes)) {
  const int B = static_cast<int>(size_.size());
  VICAL_CHECK(static_cast<int>(rows_of_H.size()) == B);
  offset_.resize(B + 1, 0);
  for (int b = 0; b < B; ++b) offset_[b + 1] = offset_[b] + size_[b];
  n_ = offset_[B];
  // L's structure: column c has H's rows and, for every child ch in the block elimination tree
  // (the columns whose first sub-diagonal row block is c), the child's rows below it.
  rows_.resize(B);
  std::vector<std::vector<int>> children(B);
  for (int c = 0; c < B; ++c) {
    std::vector<int>& r = rows_[c];
    r.push_back(c);
    for (int x : rows_of_H[c])
      if (x > c) r.push_back(x);
    for (int ch : children[c]) r.insert(r.end(), rows_[ch].begin() + 1, rows_[ch].end());
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    r.shrink_to_fit();
    if (r.size() > 1) children[r[1]].push_back(c);
    std::vector<int>().swap(children[c]);
  }
  row_offset_.resize(B);
  height_.resize(B);
  panel_.resize(B);
  diagonal_.resize(n_);
  for (int c = 0; c < B; ++c) {
    int h = 0;
    row_offset_[c].reserve(rows_[c].size());
    for (int r : rows_[c]) {
      row_offset_[c].push_back(h);
      h += size_[r];
    }
    height_[c] = h;
    panel_[c] = num_values_;
    for (int j = 0; j < size_[c]; ++j) diagonal_[offset_[c] + j] = num_values_ + static_cast<size_t>(j) * h + j;
    num_values_ += static_cast<size_t>(h) * size_[c];
  }
}

int BlockCholesky::Position(int r, int c) const {
  const auto& rows = rows_[c];
  const auto it = std::lower_bound(rows.begin(), rows.end(), r);
  VICAL_CHECK(it != rows.end() && *it == r);
  return row_offset_[c][it - rows.begin()];
}

void BlockCholesky::SetZero() {
  values_.assign(num_values_, 0.0);
  factorised_ = false;
}

bool BlockCholesky::Factorize() {
  VICAL_CHECK(values_.size() == num_values_);
  factorised_ = false;
  const int B = num_blocks();
  Eigen::MatrixXd W;
  for (int c = 0; c < B; ++c) {
    const int t = size_[c], h = height_[c], m = h - t;
    double* P = values_.data() + panel_[c];
    Panel D(P, t, t, Eigen::OuterStride<>(h));
    // The diagonal block's Cholesky factor, from its lower triangle.
    for (int j = 0; j < t; ++j) {
      double d = D(j, j);
      for (int k = 0; k < j; ++k) d -= D(j, k) * D(j, k);
      if (!(d > 0) || !std::isfinite(d)) return false;
      d = std::sqrt(d);
      D(j, j) = d;
      for (int i = j + 1; i < t; ++i) {
        double v = D(i, j);
        for (int k = 0; k < j; ++k) v -= D(i, k) * D(j, k);
        D(i, j) = v / d;
      }
    }
    if (m == 0) continue;
    // The sub-diagonal rows: S <- S L_cc^-T.
    Panel S(P + t, m, t, Eigen::OuterStride<>(h));
    D.transpose().triangularView<Eigen::Upper>().solveInPlace<Eigen::OnTheRight>(S);
    // Subtract S S^T from the columns of its row blocks (lower triangle of W only).
    W.setZero(m, m);
    W.selfadjointView<Eigen::Lower>().rankUpdate(S);
    const std::vector<int>& rows = rows_[c];
    for (size_t a = 1; a < rows.size(); ++a) {
      const int j = rows[a], tj = size_[j], wa = row_offset_[c][a] - t;
      double* target = values_.data() + panel_[j];
      const std::vector<int>& target_rows = rows_[j];
      size_t p = 0;  // rows[a..] is a subset of rows_[j], both sorted: walk them together
      for (size_t b = a; b < rows.size(); ++b) {
        const int i = rows[b];
        while (target_rows[p] != i) ++p;
        Panel T(target + row_offset_[j][p], size_[i], tj, Eigen::OuterStride<>(height_[j]));
        T.noalias() -= W.block(row_offset_[c][b] - t, wa, size_[i], tj);
      }
    }
  }
  factorised_ = true;
  return true;
}

// Both substitutions take a column block's whole sub-diagonal panel at once: its row blocks'
// entries of X are gathered into (or scattered from) one contiguous matrix, so each column costs
// one dense product however many row blocks it has. X is row-major: a block's rows of every
// right-hand side are one contiguous run of memory, whatever the number of right-hand sides.
void BlockCholesky::Forward(RowMajorMatrix* X) const {
  RowMajorMatrix below;
  for (int c = 0; c < num_blocks(); ++c) {
    const int t = size_[c], h = height_[c], m = h - t;
    const double* P = values_.data() + panel_[c];
    const ConstPanel D(P, t, t, Eigen::OuterStride<>(h));
    auto Xc = X->middleRows(offset_[c], t);
    D.triangularView<Eigen::Lower>().solveInPlace(Xc);
    if (m == 0) continue;
    const ConstPanel S(P + t, m, t, Eigen::OuterStride<>(h));
    below.noalias() = S * Xc;
    const auto& rows = rows_[c];
    for (size_t a = 1; a < rows.size(); ++a)
      X->middleRows(offset_[rows[a]], size_[rows[a]]) -= below.middleRows(row_offset_[c][a] - t, size_[rows[a]]);
  }
}

void BlockCholesky::Backward(RowMajorMatrix* X) const {
  RowMajorMatrix below;
  for (int c = num_blocks() - 1; c >= 0; --c) {
    const int t = size_[c], h = height_[c], m = h - t;
    const double* P = values_.data() + panel_[c];
    auto Xc = X->middleRows(offset_[c], t);
    if (m > 0) {
      below.resize(m, X->cols());
      const auto& rows = rows_[c];
      for (size_t a = 1; a < rows.size(); ++a)
        below.middleRows(row_offset_[c][a] - t, size_[rows[a]]) = X->middleRows(offset_[rows[a]], size_[rows[a]]);
      const ConstPanel S(P + t, m, t, Eigen::OuterStride<>(h));
      Xc.noalias() -= S.transpose() * below;
    }
    const ConstPanel D(P, t, t, Eigen::OuterStride<>(h));
    D.transpose().triangularView<Eigen::Upper>().solveInPlace(Xc);
  }
}

Eigen::MatrixXd BlockCholesky::Substitute(const Eigen::MatrixXd& B, bool backward) const {
  VICAL_CHECK_MSG(factorised_ && B.rows() == n_, "BlockCholesky: a solve without a factorisation");
  // At least 4 columns per group: fewer do not repay a thread.
  const int k = static_cast<int>(B.cols());
  const int groups = std::max(1, std::min(num_threads_, k / 4));
  Eigen::MatrixXd X(n_, k);
  auto run = [&](int g) {
    const int first = k * g / groups, last = k * (g + 1) / groups;
    RowMajorMatrix Y = B.middleCols(first, last - first);
    Forward(&Y);
    if (backward) Backward(&Y);
    X.middleCols(first, last - first) = Y;
  };
  std::vector<std::thread> workers;
  for (int g = 1; g < groups; ++g) workers.emplace_back(run, g);
  run(0);
  for (auto& w : workers) w.join();
  return X;
}

Eigen::MatrixXd BlockCholesky::Solve(const Eigen::MatrixXd& B) const { return Substitute(B, true); }

Eigen::MatrixXd BlockCholesky::SolveL(const Eigen::MatrixXd& B) const { return Substitute(B, false); }

}  // namespace vical

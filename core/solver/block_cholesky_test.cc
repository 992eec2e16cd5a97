// The in-place block Cholesky against Eigen's dense LLT on random block-sparse information
// matrices shaped like vical's (a band of knots in time, long-range blocks, a dense border of
// calibration blocks at the end), assembled as sums of J^T J of random factors.
#include "core/solver/block_cholesky.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <random>

namespace vical {
namespace {

struct Problem {
  std::vector<int> sizes, offsets;
  std::vector<std::vector<int>> rows_of;  // per column block: row blocks > it
  Eigen::MatrixXd H;                      // dense, for the reference
};

// `B` blocks: each factor touches a window of `band` consecutive blocks, one random earlier or
// later block (fill) and the last `border` blocks.
Problem RandomProblem(int B, int band, int border, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> size_of(0, 3);
  const int kSizes[] = {1, 2, 3, 6};
  Problem p;
  p.offsets.push_back(0);
  for (int b = 0; b < B; ++b) {
    p.sizes.push_back(kSizes[size_of(rng)]);
    p.offsets.push_back(p.offsets.back() + p.sizes.back());
  }
  const int n = p.offsets.back();
  p.H = Eigen::MatrixXd::Zero(n, n);
  p.rows_of.assign(B, {});
  std::normal_distribution<double> g;
  std::uniform_int_distribution<int> any(0, B - border - 1);
  for (int start = 0; start + band <= B - border; ++start) {
    std::vector<int> blocks;
    for (int k = 0; k < band; ++k) blocks.push_back(start + k);
    const int far = any(rng);
    if (std::find(blocks.begin(), blocks.end(), far) == blocks.end()) blocks.push_back(far);
    for (int k = B - border; k < B; ++k) blocks.push_back(k);
    int cols = 0;
    for (int b : blocks) cols += p.sizes[b];
    Eigen::MatrixXd J(cols + 2, cols);
    for (int i = 0; i < J.size(); ++i) J.data()[i] = g(rng);
    const Eigen::MatrixXd M = J.transpose() * J;
    int ci = 0;
    for (int a : blocks) {
      int cj = 0;
      for (int b : blocks) {
        p.H.block(p.offsets[a], p.offsets[b], p.sizes[a], p.sizes[b]) += M.block(ci, cj, p.sizes[a], p.sizes[b]);
        if (b > a) p.rows_of[a].push_back(b);
        cj += p.sizes[b];
      }
      ci += p.sizes[a];
    }
  }
  return p;
}

// H's lower block triangle into the factor's storage.
void Assemble(const Problem& p, BlockCholesky* L) {
  L->SetZero();
  for (int c = 0; c < L->num_blocks(); ++c) {
    double* panel = L->values() + L->PanelStart(c);
    for (int r : L->rows(c)) {
      Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> blk(panel + L->Position(r, c), p.sizes[r], p.sizes[c],
                                                               Eigen::OuterStride<>(L->height(c)));
      blk = p.H.block(p.offsets[r], p.offsets[c], p.sizes[r], p.sizes[c]);
    }
  }
}

TEST(BlockCholesky, SolvesLikeTheDenseFactorisationWithFill) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Problem p = RandomProblem(60, 4, 3, seed);
    BlockCholesky L(p.sizes, p.rows_of);
    ASSERT_EQ(L.dim(), p.H.rows());
    Assemble(p, &L);
    ASSERT_TRUE(L.Factorize());
    std::mt19937 rng(seed);
    std::normal_distribution<double> g;
    Eigen::MatrixXd B(L.dim(), 3);
    for (int i = 0; i < B.size(); ++i) B.data()[i] = g(rng);
    const Eigen::LLT<Eigen::MatrixXd> dense(p.H);
    const Eigen::MatrixXd X = dense.solve(B);
    // Relative to the solution's size; the matrices' condition numbers are ~1e4.
    EXPECT_LE((L.Solve(B) - X).norm(), 1e-10 * X.norm()) << "seed " << seed;
    // L^-1 B: its Gram matrix is B^T H^-1 B, and it equals the dense factor's forward solve.
    const Eigen::MatrixXd Y = L.SolveL(B);
    EXPECT_LE((Y.transpose() * Y - B.transpose() * X).norm(), 1e-10 * (B.transpose() * X).norm());
    const Eigen::MatrixXd Yd = dense.matrixL().solve(B);
    EXPECT_LE((Y - Yd).norm(), 1e-10 * Yd.norm());
    // The long-range blocks made fill: L has blocks H lacks.
    size_t l_blocks = 0, h_blocks = 0;
    for (int c = 0; c < L.num_blocks(); ++c) {
      l_blocks += L.rows(c).size();
      std::vector<int> h = p.rows_of[c];
      std::sort(h.begin(), h.end());
      h_blocks += std::unique(h.begin(), h.end()) - h.begin() + 1;
    }
    EXPECT_GT(l_blocks, h_blocks);
  }
}

TEST(BlockCholesky, RefusesAMatrixThatIsNotPositiveDefinite) {
  Problem p = RandomProblem(30, 3, 2, 7);
  BlockCholesky L(p.sizes, p.rows_of);
  // A direction no factor determines: one coordinate's row and column of H made zero.
  const int i = p.offsets[10];
  p.H.row(i).setZero();
  p.H.col(i).setZero();
  Assemble(p, &L);
  EXPECT_FALSE(L.Factorize());
  EXPECT_FALSE(L.factorised());
}

}  // namespace
}  // namespace vical

#include "core/diagnostics/score_statistics.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/diagnostics/statistics.h"
#include "core/solver/fixed_information.h"
#include "core/util/error.h"

namespace vical {

std::vector<ScoreTestResult> ScoreTests(const CovarianceResult& ext, const std::vector<CandidateEffect>& candidates) {
  VICAL_CHECK(ext.ok);
  // Index set B: every candidate's tangent coordinates in `ext.joint`.
  std::vector<int> B;
  std::vector<std::vector<int>> local(candidates.size());  // positions of each candidate within B
  std::map<std::string, std::pair<int, int>> var_range;      // variable -> (position in B, size)
  for (size_t c = 0; c < candidates.size(); ++c) {
    for (const std::string& v : candidates[c].variables) {
      const auto it = ext.offsets.find(v);
      if (it == ext.offsets.end()) VICAL_THROW("score test: '" << v << "' is not a free calibration variable");
      const int tangent = ext.tangent_sizes.at(v);
      if (!var_range.count(v)) {
        var_range[v] = {static_cast<int>(B.size()), tangent};
        for (int i = 0; i < tangent; ++i) B.push_back(it->second + i);
      }
      for (int i = 0; i < tangent; ++i) local[c].push_back(var_range[v].first + i);
    }
  }
  const int nB = static_cast<int>(B.size());
  Eigen::MatrixXd C_BB(nB, nB);
  for (int i = 0; i < nB; ++i)
    for (int j = 0; j < nB; ++j) C_BB(i, j) = ext.joint(B[i], B[j]);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(C_BB);
  const Eigen::MatrixXd S_B = ldlt.solve(Eigen::MatrixXd::Identity(nB, nB));

  std::vector<ScoreTestResult> out;
  for (size_t c = 0; c < candidates.size(); ++c) {
    ScoreTestResult r;
    r.effect = candidates[c].effect;
    r.variables = candidates[c].variables;
    const auto& idx = local[c];
    const int k = static_cast<int>(idx.size());
    r.dof = k;
    Eigen::MatrixXd S_e(k, k);
    Eigen::VectorXd g(k);
    for (int i = 0; i < k; ++i) {
      g[i] = ext.gradient[B[idx[i]]];
      for (int j = 0; j < k; ++j) S_e(i, j) = S_B(idx[i], idx[j]);
    }
    const Eigen::LDLT<Eigen::MatrixXd> s(S_e);
    const Eigen::VectorXd step = -s.solve(g);
    const Eigen::MatrixXd S_inv = s.solve(Eigen::MatrixXd::Identity(k, k));
    r.statistic = std::max(0.0, -g.dot(step));
    r.predicted_gain = 0.5 * r.statistic;
    r.log10_p = Log10ChiSquareSurvival(r.statistic, k);
    int pos = 0;
    for (const std::string& v : r.variables) {
      const int t = var_range[v].second;
      r.predicted_step[v] = step.segment(pos, t);
      r.step_sigma[v] = S_inv.diagonal().segment(pos, t).cwiseMax(0.0).cwiseSqrt();
      pos += t;
    }
    out.push_back(std::move(r));
  }
  AdjustHolm(&out);
  return out;
}

std::vector<ScoreTestResult> ScoreTests(const CovarianceResult& extended, const Eigen::VectorXd& gradient,
                                        const std::vector<CandidateEffect>& candidates,
                                        const std::vector<std::string>& held) {
  VICAL_CHECK_MSG(extended.ok && extended.factor, "score tests with a gradient need the extended model's factorisation");
  const InformationFactor& F = *extended.factor;
  // The marginal step sigmas as in the tests at an optimum, with the calibration gradient from `gradient`.
  CovarianceResult cov = extended;
  for (const auto& [name, off] : cov.offsets)
    cov.gradient.segment(off, cov.tangent_sizes.at(name)) = gradient.segment(F.Offset(name), cov.tangent_sizes.at(name));
  std::vector<ScoreTestResult> out = ScoreTests(cov, candidates);
  // The gains need the held variables' columns of the inverse: calibration variables only.
  for (const std::string& v : held)
    if (!extended.offsets.count(v)) return out;
  const DecreasePredictor predict(F, gradient);
  const double base = predict.Decrease(held);
  for (ScoreTestResult& r : out) {
    std::vector<std::string> held_e;
    for (const std::string& v : held)
      if (std::find(r.variables.begin(), r.variables.end(), v) == r.variables.end()) held_e.push_back(v);
    std::map<std::string, Eigen::VectorXd> step;
    const double gain = std::max(0.0, predict.Decrease(held_e, &step) - base);
    r.predicted_gain = gain;
    r.statistic = 2.0 * gain;
    r.log10_p = Log10ChiSquareSurvival(r.statistic, r.dof);
    for (auto& [v, d] : r.predicted_step) d = step.at(v);
  }
  AdjustHolm(&out);
  return out;
}

void AdjustHolm(std::vector<ScoreTestResult>* tests) {
  std::vector<double> p;
  for (const auto& t : *tests) p.push_back(t.log10_p);
  const std::vector<double> adjusted = HolmAdjustLog10(p);
  for (size_t i = 0; i < tests->size(); ++i) (*tests)[i].log10_p_adjusted = adjusted[i];
}

}  // namespace vical

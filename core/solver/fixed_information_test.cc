// The noise-level redundancies of ResidualRedundancy (fixed_information.h) on a linear problem whose
// traces tr(H^-1 H_k) are known exactly: three parameters seen by two kinds of scalar factors, a
// weak, numerous kind ("many": 400 rows) and a strong, scarce one ("few": 6 rows, 30 times the
// weight) that fixes most of the estimate, so that the few absorb nearly all of the 3 parameters.
// The estimate must be within 4 of its standard errors of the exact trace, and the standard error
// within the bound of probes in each kind's residual space, sqrt(2 tr / probes).
#include <gtest/gtest.h>

#include <ceres/sized_cost_function.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <cmath>
#include <random>

#include "core/solver/fixed_information.h"
#include "core/solver/solver.h"

namespace vical {
namespace {

// r = j . x - y.
class LinearResidual final : public ceres::SizedCostFunction<1, 3> {
 public:
  LinearResidual(const Eigen::Vector3d& j, double y) : j_(j), y_(y) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = j_.dot(Eigen::Map<const Eigen::Vector3d>(p[0])) - y_;
    if (J && J[0])
      for (int i = 0; i < 3; ++i) J[0][i] = j_[i];
    return true;
  }

 private:
  Eigen::Vector3d j_;
  double y_;
};

TEST(ResidualRedundancy, TracesOfAWeakAndAStrongKindWithinTheirStandardErrors) {
  EstimatorGraph graph;
  const double start[3] = {0, 0, 0};
  double* x = graph.AddCalibrationVariable("x", "x", 3, ManifoldKind::kEuclidean, "1", start);
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  Eigen::Matrix3d H_many = Eigen::Matrix3d::Zero(), H_few = Eigen::Matrix3d::Zero();
  auto add = [&](const char* kind, double weight, Eigen::Matrix3d* H) {
    // The parameters in units of very different size (as a spline's knots, a photometric gain and an
    // exposure time in seconds are): the traces do not depend on them, probes in the parameter space do.
    const Eigen::Vector3d j = weight * Eigen::Vector3d(n01(rng), 100 * n01(rng), 0.01 * n01(rng));
    *H += j * j.transpose();
    Factor f;
    f.kind = kind;
    f.measurement_dim = 1;
    f.num_measurements = 1;
    f.cost = std::make_shared<LinearResidual>(j, weight * n01(rng));
    f.blocks = {x};
    graph.AddFactor(std::move(f));
  };
  for (int i = 0; i < 400; ++i) add("many", 1.0, &H_many);
  for (int i = 0; i < 6; ++i) add("few", 30.0, &H_few);
  const CovarianceResult cov = ComputeCovariance(graph, /*keep_factor=*/true);
  ASSERT_TRUE(cov.ok && cov.factor) << cov.message;
  const Eigen::Matrix3d H = H_many + H_few, H_inv = H.inverse();
  const std::map<std::string, double> exact = {{"many", (H_inv * H_many).trace()}, {"few", (H_inv * H_few).trace()}};
  for (const int probes : {6, 24}) {
    const auto red = ResidualRedundancy(graph, *cov.factor, probes, 1);
    for (const auto& [kind, trace] : exact) {
      SCOPED_TRACE(kind + ", " + std::to_string(probes) + " probes");
      const KindRedundancy& r = red.at(kind);
      EXPECT_EQ(r.components, kind == "many" ? 400 : 6);
      EXPECT_LE(std::abs(r.absorbed - trace), 4 * r.absorbed_se + 1e-12) << r.absorbed << " for " << trace;
      // The standard error's bound, with room for its own estimate from `probes` samples (its
      // relative scatter is about 1 / sqrt(2 (probes - 1)): 2.5 of it).
      EXPECT_LE(r.absorbed_se, std::sqrt(2 * trace / probes) * (1 + 2.5 / std::sqrt(2.0 * (probes - 1))));
    }
  }
}


// r = a + b t - y: one scalar measurement of a line.
class LineResidual final : public ceres::SizedCostFunction<1, 2> {
 public:
  LineResidual(double t, double y) : t_(t), y_(y) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = p[0][0] + p[0][1] * t_ - y_;
    if (J && J[0]) J[0][0] = 1.0, J[0][1] = t_;
    return true;
  }

 private:
  double t_, y_;
};

// r = j0 b + j1 n_1 + j2 n_2 - y: a calibration scalar b and two nuisance scalars.
class ThreeScalarResidual final : public ceres::SizedCostFunction<1, 1, 1, 1> {
 public:
  ThreeScalarResidual(const Eigen::Vector3d& j, double y) : j_(j), y_(y) {}
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    r[0] = j_[0] * p[0][0] + j_[1] * p[1][0] + j_[2] * p[2][0] - y_;
    for (int b = 0; b < 3; ++b)
      if (J && J[b]) J[b][0] = j_[b];
    return true;
  }

 private:
  Eigen::Vector3d j_;
  double y_;
};

// One replicate's variances of the studied coordinate, and the study's.
struct Replicate {
  double estimate = 0, model = 0, clustered = 0, scores = 0, per_factor = 0;
};
struct Study {
  double actual = 0;  // the estimates' variance over the replicates
  double model = 0, clustered = 0, scores = 0, per_factor = 0;  // mean variances
  double clustered_sd = 0;  // the clustered variance's scatter
  int replicates = 0;
};
Study Summarise(const std::vector<Replicate>& reps) {
  Study s;
  s.replicates = static_cast<int>(reps.size());
  const double R = reps.size();
  double mean = 0;
  for (const Replicate& r : reps) {
    mean += r.estimate / R;
    s.model += r.model / R, s.clustered += r.clustered / R, s.scores += r.scores / R, s.per_factor += r.per_factor / R;
  }
  for (const Replicate& r : reps) {
    s.actual += (r.estimate - mean) * (r.estimate - mean) / (R - 1);
    s.clustered_sd += (r.clustered - s.clustered) * (r.clustered - s.clustered) / (R - 1);
  }
  s.clustered_sd = std::sqrt(s.clustered_sd);
  return s;
}
// The covariances of one fitted graph (at its least-squares estimate): coordinate `k` of the
// calibration variables, clusters of one second.
Replicate Variances(const EstimatorGraph& graph, int k, double estimate, int expected_clusters) {
  Replicate r;
  r.estimate = estimate;
  const CovarianceResult cov = ComputeCovariance(graph, /*keep_factor=*/true);
  EXPECT_TRUE(cov.ok && cov.factor) << cov.message;
  if (!cov.factor) return r;
  const ClusteredCovarianceResult c = ClusteredCovariance(graph, *cov.factor, 1000000000, 2);
  EXPECT_EQ(c.clusters, expected_clusters);
  const ClusteredCovarianceResult f = ClusteredCovariance(graph, *cov.factor, 0, 2);
  EXPECT_EQ(f.clusters, static_cast<int>(graph.factors().size()));
  r.model = cov.joint(k, k), r.clustered = c.joint(k, k), r.scores = c.scores(k, k), r.per_factor = f.joint(k, k);
  return r;
}

// Lines fitted to G = 40 clusters of K = 20 unit-sigma measurements each; with `tau` > 0 a misfit
// the noise model does not know: every measurement of cluster c also carries the cluster's own
// offset u_c ~ N(0, tau^2) (a frame's rendering error, the same in all its pixels). Each
// measurement is its own factor (t_ns inside its cluster's second), so the clusters come from the
// time window and not from the factors. Studied: the slope.
Study StudyLines(double tau, int replicates) {
  constexpr int kClusters = 40, kPerCluster = 20;
  std::mt19937 rng(11);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> spread(-1, 1);
  std::vector<Replicate> reps;
  for (int rep = 0; rep < replicates; ++rep) {
    EstimatorGraph graph;
    const double start[2] = {0, 0};
    double* x = graph.AddCalibrationVariable("line", "line", 2, ManifoldKind::kEuclidean, "1", start);
    Eigen::Matrix2d H = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (int c = 0; c < kClusters; ++c) {
      const double centre = spread(rng), u = tau * n01(rng);
      for (int k = 0; k < kPerCluster; ++k) {
        const double t = centre + 0.1 * spread(rng), y = 0.5 + 2.0 * t + u + n01(rng);
        const Eigen::Vector2d j(1.0, t);
        H += j * j.transpose();
        b += j * y;
        Factor f;
        f.kind = "line";
        f.measurement_dim = 1;
        f.cost = std::make_shared<LineResidual>(t, y);
        f.blocks = {x};
        f.t_ns = static_cast<int64_t>(c) * 1000000000 + k;
        graph.AddFactor(std::move(f));
      }
    }
    const Eigen::Vector2d fit = H.inverse() * b;  // the least-squares fit
    x[0] = fit[0], x[1] = fit[1];
    reps.push_back(Variances(graph, 1, x[1], kClusters));
  }
  return Summarise(reps);
}

// A calibration scalar b among nuisance variables that absorb much of every cluster's noise, as
// a spline's knots do: G = 60 clusters of K = 3 unit-sigma measurements, nuisance n_c shared by
// clusters c - 1 and c (61 of them, a band as the knots'), random coefficients. 61 of the 180
// residual components go into the nuisance, a third of each cluster's noise. Studied: b.
Study StudyNuisance(int replicates) {
  constexpr int kClusters = 60, kPerCluster = 3;
  std::mt19937 rng(17);
  std::normal_distribution<double> n01;
  std::vector<Replicate> reps;
  for (int rep = 0; rep < replicates; ++rep) {
    EstimatorGraph graph;
    const double start[1] = {0};
    double* b = graph.AddCalibrationVariable("b", "b", 1, ManifoldKind::kEuclidean, "1", start);
    std::vector<double*> nuisance;
    for (int k = 0; k <= kClusters; ++k) {
      Variable v;
      v.name = "n" + std::to_string(k);
      v.group = "nuisance";
      v.data = graph.Allocate(1);
      v.size = 1;
      v.order_key = k;
      nuisance.push_back(v.data);
      graph.AddVariable(std::move(v));
    }
    const int n = kClusters + 2;  // b, n_0 .. n_G
    Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
    for (int c = 0; c < kClusters; ++c)
      for (int k = 0; k < kPerCluster; ++k) {
        const Eigen::Vector3d j(n01(rng), n01(rng), n01(rng));
        const double y = 1.0 * j[0] + n01(rng);  // the truth: b = 1, nuisance 0
        const int cols[3] = {0, 1 + c, 2 + c};
        for (int p = 0; p < 3; ++p) {
          g[cols[p]] += j[p] * y;
          for (int q = 0; q < 3; ++q) H(cols[p], cols[q]) += j[p] * j[q];
        }
        Factor f;
        f.kind = "scalar";
        f.measurement_dim = 1;
        f.cost = std::make_shared<ThreeScalarResidual>(j, y);
        f.blocks = {b, nuisance[c], nuisance[c + 1]};
        f.t_ns = static_cast<int64_t>(c) * 1000000000 + k;
        graph.AddFactor(std::move(f));
      }
    const Eigen::VectorXd fit = H.ldlt().solve(g);
    b[0] = fit[0];
    for (int k = 0; k <= kClusters; ++k) nuisance[k][0] = fit[1 + k];
    reps.push_back(Variances(graph, 0, b[0], kClusters));
  }
  return Summarise(reps);
}

// The tolerance: 4 combined standard errors of the replicates' variance (relative standard error
// sqrt(2 / (R - 1)), 0.071 at R = 400) and of the clustered variance's mean (its scatter / sqrt(R)).
double Tolerance(const Study& s) {
  const double actual_se = s.actual * std::sqrt(2.0 / (s.replicates - 1));
  const double clustered_se = s.clustered_sd / std::sqrt(static_cast<double>(s.replicates));
  return 4 * std::hypot(actual_se, clustered_se);
}

TEST(ClusteredCovariance, ShowsAMisfitAlikeWithinClustersThatTheModelsCovarianceMisses) {
  const Study s = StudyLines(/*tau=*/1.0, 400);
  // The offsets raise the slope's variance about 1 + K tau^2 x (a cluster's share) times: H^-1 is
  // far too small, and so is the sandwich of single measurements.
  EXPECT_LT(s.model, 0.3 * s.actual) << s.model << " vs " << s.actual;
  EXPECT_LT(s.per_factor, 0.3 * s.actual) << s.per_factor << " vs " << s.actual;
  // Exact only where the noise model is right: here the absorbed part is computed with unit
  // noise where the clusters have 21 times that along their offsets, which can leave up to the
  // clusters' leverage on the slope, about 2 / G = 5 % of the variance, out.
  EXPECT_NEAR(s.clustered, s.actual, Tolerance(s) + 0.05 * s.actual) << s.clustered << " vs " << s.actual;
}

TEST(ClusteredCovariance, IsTheModelsCovarianceWhereTheNoiseModelIsRight) {
  const Study s = StudyLines(/*tau=*/0.0, 400);
  EXPECT_NEAR(s.model, s.actual, Tolerance(s));
  EXPECT_NEAR(s.clustered, s.actual, Tolerance(s)) << s.clustered << " vs " << s.actual;
  EXPECT_NEAR(s.per_factor, s.model, 0.1 * s.model);  // 800 clusters: within a few per cent
}

TEST(ClusteredCovariance, PutsBackTheNoiseThatNuisanceVariablesAbsorbed) {
  const Study s = StudyNuisance(400);
  EXPECT_NEAR(s.model, s.actual, Tolerance(s));
  // The plain sandwich of the scores misses what the nuisance took from each cluster (measured:
  // 20 % of the variance; its mean over 400 replicates scatters by 1 %)...
  EXPECT_LT(s.scores, 0.9 * s.model) << s.scores << " vs " << s.model;
  // ...which the absorbed part puts back.
  EXPECT_NEAR(s.clustered, s.actual, Tolerance(s)) << s.clustered << " vs " << s.actual;
}

}  // namespace
}  // namespace vical

// Model discovery on simulated data: each effect of ../shared/formats.md hidden alone at a
// realistic magnitude is found first from the basic model, its parameters are recovered, and the
// measured gain is significant; two hidden effects are both found; a null dataset yields none.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "core/diagnostics/residual_analysis.h"
#include "core/diagnostics/statistics.h"
#include "core/geometry/so3.h"
#include "core/pipeline/discovery.h"
#include "core/pipeline/discovery_report.h"
#include "core/pipeline/extended_model.h"
#include "core/diagnostics/residual_report.h"
#include "core/simulation/simulator.h"
#include "core/simulation/study.h"
#include "core/solver/fixed_information.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

const std::string kProfiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";

class DiscoveryTest : public ::testing::Test {
 protected:
  void SetUp() override { RegisterBuiltinPlugins(&registry_); }

  DiscoveryResult Run(const std::string& scenario, const std::string& profile, SimulationTruth* truth) {
    const Scenario sc = LoadScenario(kProfiles + "scenarios/effects/" + scenario + ".yaml");
    const Dataset d = Simulate(sc, registry_, 0, truth);
    return Discover(d, LoadProfile(kProfiles + "discover/" + profile + ".yaml"), registry_, DiscoveryOptions{}, {});
  }

  // The accepted step's measured likelihood-ratio statistic -2 delta_cost is significant at the
  // discovery's alpha for the effect's degrees of freedom.
  static void ExpectSignificantGain(const DiscoveryStep& st) {
    ASSERT_TRUE(st.has_gain);
    int dof = 0;
    for (const auto& c : st.candidates)
      if (c.effect == st.accepted) dof = c.dof;
    ASSERT_GT(dof, 0);
    EXPECT_LT(st.delta_cost, 0);
    EXPECT_GT(-2 * st.delta_cost, ChiSquareQuantileUpper(DiscoveryOptions{}.alpha, dof)) << st.accepted;
    EXPECT_LT(st.delta_bic, 0) << st.accepted;
  }

  // The estimated effects' parameters (at least one), the extrinsics and the time offset within 4
  // of their sigmas of the truth.
  static void ExpectRecoveredWithin4Sigma(const CalibrationReport& report, const SimulationTruth& truth) {
    std::vector<std::string> names;
    std::vector<double> errors, sigmas;
    CompareImuIntrinsics(report, truth, &names, &errors, &sigmas);
    ASSERT_FALSE(names.empty());
    for (size_t i = 0; i < names.size(); ++i)
      EXPECT_LE(std::abs(errors[i]), 4 * sigmas[i]) << names[i] << " error " << errors[i] << " sigma " << sigmas[i];
    std::vector<double> e, s;
    CompareToTruth(report, truth, &e, &s);
    for (size_t i = 0; i < e.size(); ++i) EXPECT_LE(std::abs(e[i]), 4 * s[i]) << StudyParameterNames()[i];
  }

  PluginRegistry registry_;
};

class HiddenImuEffect : public DiscoveryTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(HiddenImuEffect, IsFoundFirstRecoveredAndWorthItsParameters) {
  const std::string effect = GetParam();
  SimulationTruth truth;
  const DiscoveryResult r = Run(effect, "sim", &truth);
  ASSERT_FALSE(r.causes.empty()) << FormatDiscoverySummary(r);
  EXPECT_EQ(r.causes.front(), effect) << FormatDiscoverySummary(r);
  EXPECT_EQ(r.causes.size(), 1u) << FormatDiscoverySummary(r);
  ExpectSignificantGain(r.steps.front());
  // One Gauss-Newton step predicts the refit's gain: the model is linear in the intrinsics and the
  // trajectory moves little, so the two agree to well within 20 %.
  const DiscoveryStep& st = r.steps.front();
  EXPECT_NEAR(st.candidates.front().predicted_gain, -st.delta_cost, 0.2 * -st.delta_cost);
  // The final model recovers the hidden parameters, and the extrinsics, within 4 sigma.
  ExpectRecoveredWithin4Sigma(r.final_report, truth);
  // The noise levels re-estimated at the final model are the simulated ones (the profile's): the
  // estimate of a level from `redundancy` free components has a relative standard deviation of
  // 1/sqrt(2 redundancy) (about 1 % here); 4 of them. At the start the unmodelled effect counted
  // as noise of its sensor.
  ASSERT_EQ(r.final_report.noise_levels.size(), 3u);
  for (const auto& n : r.final_report.noise_levels) {
    const double sd = 1 / std::sqrt(2 * n.redundancy);
    EXPECT_NEAR(n.estimated / n.assumed, 1.0, 4 * sd) << effect << " " << n.kind;
  }
  for (const auto& n : r.start_noise_levels) std::printf("%s: %s level at the start %.4f of the simulated\n",
                                                         effect.c_str(), n.kind.c_str(), n.estimated / n.assumed);
}

INSTANTIATE_TEST_SUITE_P(Effects, HiddenImuEffect,
                         ::testing::Values("accel-scale-misalignment", "gyro-scale-misalignment", "gyro-accel-rotation",
                                           "g-sensitivity", "accel-axis-displacement"),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

// The camera and clock side: a clock drift, a rolling shutter, a larger printed target, a stale
// camchain, each hidden alone at a realistic magnitude (profiles/scenarios/effects/).
class HiddenCameraEffect : public DiscoveryTest, public ::testing::WithParamInterface<std::string> {};

TEST_P(HiddenCameraEffect, IsFoundAloneRecoveredAndWorthItsParameters) {
  const std::string effect = GetParam();
  SimulationTruth truth;
  const DiscoveryResult r = Run(effect, "sim", &truth);
  ASSERT_EQ(r.causes, std::vector<std::string>{effect}) << FormatDiscoverySummary(r);
  ExpectSignificantGain(r.steps.front());
  // The effect's parameters, the extrinsics and the time offset within 4 sigma of the truth; how far
  // the model without the effect had them (the bias of not modelling it) goes to the test's log.
  ExpectRecoveredWithin4Sigma(r.final_report, truth);
  const ModelSnapshot& before = r.steps.front().model;
  // Not modelling the effect biased the translation or the time offset by more than 4 of the final
  // model's sigmas (the bias the issue measures; each effect here is large enough to show it).
  double z_before = std::abs(before.timeshift_cam_imu_s - truth.timeshift_cam_imu_s) / r.final_report.sigma_timeshift_s;
  for (int i = 0; i < 3; ++i)
    z_before = std::max(z_before, std::abs(before.T_cam_imu.t[i] - truth.T_cam_imu.t[i]) /
                                      r.final_report.sigma_translation_m[i]);
  EXPECT_GT(z_before, 4.0) << effect;
  const Pose dT = before.T_cam_imu * truth.T_cam_imu.Inverse(), dT_after = r.final_report.T_cam_imu * truth.T_cam_imu.Inverse();
  std::printf("%s: T_cam_imu error %.2f mm %.3f deg, time offset %.3f ms before; %.2f mm %.3f deg, %.3f ms after\n",
              effect.c_str(), 1e3 * dT.t.norm(), RotationAngle(dT.R) * 180 / M_PI,
              1e3 * (before.timeshift_cam_imu_s - truth.timeshift_cam_imu_s), 1e3 * dT_after.t.norm(),
              RotationAngle(dT_after.R) * 180 / M_PI, 1e3 * (r.final_report.timeshift_cam_imu_s - truth.timeshift_cam_imu_s));
}

INSTANTIATE_TEST_SUITE_P(Effects, HiddenCameraEffect,
                         ::testing::Values("time-drift", "rolling-shutter", "target-scale", "camera-intrinsics"),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

// The closed-world guard: with the camera-side candidates switched off, a dataset hiding one of
// them must end with no cause and an `unexplained` finding naming the sensor and the signature,
// not with IMU effects that absorb it (which biased T_cam_imu by up to 5 mm).
struct ClosedWorldCase {
  std::string effect, sensor, signature;  // the finding expected: its sensor and a word of it
};
void PrintTo(const ClosedWorldCase& c, std::ostream* os) { *os << c.effect; }
class ClosedWorld : public DiscoveryTest, public ::testing::WithParamInterface<ClosedWorldCase> {};

TEST_P(ClosedWorld, EffectOutsideTheCandidatesEndsUnexplained) {
  const ClosedWorldCase& c = GetParam();
  const Scenario sc = LoadScenario(kProfiles + "scenarios/effects/" + c.effect + ".yaml");
  const Dataset d = Simulate(sc, registry_, 0, nullptr);
  DiscoveryOptions options;
  options.candidates = {"time-offset", "accel-scale-misalignment", "gyro-scale-misalignment", "gyro-accel-rotation",
                        "g-sensitivity", "accel-axis-displacement"};
  const DiscoveryResult r = Discover(d, LoadProfile(kProfiles + "discover/sim.yaml"), registry_, options, {});
  const std::string summary = FormatDiscoverySummary(r);
  EXPECT_TRUE(r.causes.empty()) << summary;
  bool named = false;
  for (const auto& u : r.unexplained)
    named = named || (u.sensor == c.sensor && u.signature.find(c.signature) != std::string::npos);
  EXPECT_TRUE(named) << "expected a finding on the " << c.sensor << " with '" << c.signature << "'\n" << summary;
}

INSTANTIATE_TEST_SUITE_P(CameraSide, ClosedWorld,
                         ::testing::Values(ClosedWorldCase{"time-drift", "camera clock", "drifts linearly"},
                                           ClosedWorldCase{"rolling-shutter", "camera", "rolling shutter"},
                                           ClosedWorldCase{"target-scale", "accelerometer", "acceleration"},
                                           ClosedWorldCase{"camera-intrinsics", "camera", "near"}),
                         [](const auto& info) {
                           std::string n = info.param.effect;
                           for (char& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

TEST_F(DiscoveryTest, HiddenTimeOffsetIsFoundFromAModelWithoutIt) {
  SimulationTruth truth;
  const DiscoveryResult r = Run("time-offset", "sim-no-time-offset", &truth);
  ASSERT_FALSE(r.causes.empty()) << FormatDiscoverySummary(r);
  EXPECT_EQ(r.causes.front(), "time-offset") << FormatDiscoverySummary(r);
  EXPECT_EQ(r.causes.size(), 1u) << FormatDiscoverySummary(r);
  ExpectSignificantGain(r.steps.front());
  EXPECT_LE(std::abs(r.final_report.timeshift_cam_imu_s - truth.timeshift_cam_imu_s),
            4 * r.final_report.sigma_timeshift_s);
}

TEST_F(DiscoveryTest, TwoHiddenEffectsAreBothFound) {
  SimulationTruth truth;
  const DiscoveryResult r = Run("two-effects", "sim", &truth);
  ASSERT_EQ(r.causes.size(), 2u) << FormatDiscoverySummary(r);
  EXPECT_TRUE((r.causes[0] == "accel-axis-displacement" && r.causes[1] == "gyro-scale-misalignment") ||
              (r.causes[1] == "accel-axis-displacement" && r.causes[0] == "gyro-scale-misalignment"))
      << FormatDiscoverySummary(r);
  for (size_t i = 0; i < 2; ++i) ExpectSignificantGain(r.steps[i]);
}

TEST_F(DiscoveryTest, TwoHiddenEffectsOnEitherSideAreBothFound) {
  // A rolling shutter and an axis displacement: one camera-side and one IMU effect at once.
  SimulationTruth truth;
  const DiscoveryResult r = Run("rolling-shutter-and-axis-displacement", "sim", &truth);
  ASSERT_EQ(r.causes.size(), 2u) << FormatDiscoverySummary(r);
  EXPECT_THAT(r.causes, ::testing::UnorderedElementsAre("rolling-shutter", "accel-axis-displacement"))
      << FormatDiscoverySummary(r);
  for (size_t i = 0; i < 2; ++i) ExpectSignificantGain(r.steps[i]);
  ExpectRecoveredWithin4Sigma(r.final_report, truth);
}

TEST_F(DiscoveryTest, NullDatasetYieldsNoCause) {
  SimulationTruth truth;
  const DiscoveryResult r = Run("none", "sim", &truth);
  EXPECT_TRUE(r.causes.empty()) << FormatDiscoverySummary(r);
  EXPECT_TRUE(r.unexplained.empty()) << FormatDiscoverySummary(r);
  ASSERT_EQ(r.steps.size(), 1u);
  EXPECT_EQ(r.steps[0].candidates.size(), 9u);  // five IMU effects and four camera-side ones
  EXPECT_TRUE(r.steps[0].accepted.empty());
  // discovery.json is written with the formats.md keys.
  testing::TempDir dir;
  WriteDiscoveryJson(r, (dir.path() / "discovery.json").string());
  std::ifstream in(dir.path() / "discovery.json");
  const std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* key : {"\"steps\"", "\"candidates\"", "\"statistic\"", "\"dof\"", "\"p_value\"", "\"predicted_gain\"",
                          "\"accepted\": null", "\"causes\": []", "\"unexplained\": []", "\"final\""})
    EXPECT_NE(json.find(key), std::string::npos) << key;
}

// The model discovery's refits and score tests without Ceres: on the data of a hidden size
// effect, the starting model (basic) and the extended model with every effect free at its fit.
class FixedInformationTest : public DiscoveryTest {
 protected:
  void SetUp() override {
    DiscoveryTest::SetUp();
    const Scenario sc = LoadScenario(kProfiles + "scenarios/effects/accel-axis-displacement.yaml");
    SimulationTruth truth;
    data_ = Simulate(sc, registry_, 0, &truth);
    base_ = LoadProfile(kProfiles + "discover/sim.yaml");
    base_.estimation.estimate_noise = false;  // the profile's weights, as discovery's models have them
    start_ = FitCalibration(data_, base_, registry_, {});
    Profile all = base_;
    all.model.imu_model = "size-effect";
    all.model.imu_effects = registry_.CreateImuModel("size-effect")->effects();
    extended_ = BuildCalibration(data_, all, registry_, {}, start_.get());
    cov_ = ComputeCovariance(extended_->problem->graph(), /*keep_factor=*/true);
    ASSERT_TRUE(cov_.ok && cov_.factor) << cov_.message;
  }
  Profile With(const std::vector<std::string>& effects) const {
    Profile p = base_;
    p.model.imu_model = "size-effect";
    p.model.imu_effects = effects;
    return p;
  }
  // Discovery's own helpers (core/pipeline/extended_model.h), not copies of them.
  std::vector<CandidateEffect> Candidates() const {
    return CandidateVariables(*extended_, registry_.CreateImuModel("size-effect")->effects());
  }
  std::vector<std::string> Held(const EstimatorGraph& model) const {
    return HeldVariables(extended_->problem->graph(), model);
  }
  Dataset data_;
  Profile base_;
  std::unique_ptr<FittedCalibration> start_, extended_;
  CovarianceResult cov_;
};

// A submodel refitted by SolveWithFixedInformation, preconditioned with the extended model's
// factorisation at the starting fit, reaches the optimum that Levenberg-Marquardt finds from the
// same start, and counts parameters and cost as Ceres does.
TEST_F(FixedInformationTest, RefitReachesTheLevenbergMarquardtOptimum) {
  const Profile p = With({"accel-axis-displacement"});
  const auto lm = FitCalibration(data_, p, registry_, {}, start_.get());
  const auto gn = BuildCalibration(data_, p, registry_, {}, start_.get());
  FixedInformationOptions o;
  o.function_tolerance = p.solver.function_tolerance;
  const SolverSummary s = SolveWithFixedInformation(&gn->problem->graph(), *cov_.factor, {}, o);
  ASSERT_TRUE(s.converged) << s.message;
  EXPECT_EQ(s.num_parameters, lm->report.solver.num_parameters);
  EXPECT_NEAR(s.initial_cost, lm->report.solver.initial_cost, 1e-9 * s.initial_cost);
  EXPECT_GT(s.initial_cost - s.final_cost, 100.0);  // the hidden effect: a real refit, not a no-op
  // Each stops where one more step gains at most function_tolerance x cost (here ~1e-3), i.e.
  // within sqrt(2 x 1e-3) ~ 0.05 sigma of the optimum along any direction: the two agree in cost
  // to twice the tolerance and in every calibration parameter to 0.1 sigma.
  EXPECT_NEAR(s.final_cost, lm->report.solver.final_cost, 2 * o.function_tolerance * s.final_cost);
  for (const ParameterEstimate& est : lm->report.parameters) {
    const Variable* v = gn->problem->graph().Find(est.name);
    ASSERT_NE(v, nullptr) << est.name;
    const Eigen::Map<const Eigen::VectorXd> value(v->data, v->size);
    if (v->manifold == ManifoldKind::kRotation) {
      const double angle = 2 * std::acos(std::min(1.0, std::abs(value.dot(est.value))));
      EXPECT_LE(angle, 0.1 * est.sigma.minCoeff()) << est.name;
    } else {
      for (int i = 0; i < v->size; ++i) EXPECT_LE(std::abs(value[i] - est.value[i]), 0.1 * est.sigma[i]) << est.name << "[" << i << "]";
    }
  }
}

// Where the factor does not cover the model (here the starting model's factor for the extended
// model's graph), the solver refuses, names the variable and leaves the estimate alone, so that the
// caller can run Levenberg-Marquardt instead.
TEST_F(FixedInformationTest, AFactorThatLacksAVariableIsRefusedByName) {
  const CovarianceResult small = ComputeCovariance(start_->problem->graph(), /*keep_factor=*/true);
  ASSERT_TRUE(small.ok && small.factor);
  EstimatorGraph& eg = extended_->problem->graph();
  std::vector<double> before;
  for (const Variable& v : eg.variables()) before.insert(before.end(), v.data, v.data + v.size);
  const SolverSummary s = SolveWithFixedInformation(&eg, *small.factor, {}, FixedInformationOptions{});
  EXPECT_FALSE(s.converged);
  EXPECT_THAT(s.message, ::testing::HasSubstr("is not in the information factor"));
  std::vector<double> after;
  for (const Variable& v : eg.variables()) after.insert(after.end(), v.data, v.data + v.size);
  EXPECT_EQ(before, after);
}

// The score statistic with the model's own remaining gain taken out: at the optimum it equals the
// plain statistic; moved off the optimum in the model's own parameters it stays (for a quadratic
// cost it is invariant), while the plain one, which assumes a zero gradient, does not.
TEST_F(FixedInformationTest, ScoreStatisticDoesNotDependOnHowWellTheModelConverged) {
  EstimatorGraph& eg = extended_->problem->graph();
  const auto held = Held(start_->problem->graph());
  const auto plain = ScoreTests(cov_, Candidates());
  const auto corrected = ScoreTests(cov_, FactorGradient(*cov_.factor, eg), Candidates(), held);
  ASSERT_EQ(plain.size(), corrected.size());
  for (size_t i = 0; i < plain.size(); ++i)
    EXPECT_NEAR(corrected[i].statistic, plain[i].statistic, 1e-3 * plain[i].statistic + 1e-3) << plain[i].effect;
  // Move the accelerometer bias (every knot by the same offset) so that the cost rises by about 2:
  // far from converged for a refit, which stops at 1e-6 of the cost (0.09 here).
  auto cost = [&]() {
    double c = 0;
    for (const auto& r : EvaluateResiduals(eg))
      for (double v : r) c += 0.5 * v * v;
    return c;
  };
  const double c0 = cost();
  auto shift_bias = [&](double s) {
    for (Variable& v : eg.mutable_variables())
      if (v.group == "accel_bias")
        for (int i = 0; i < v.size; ++i) v.data[i] += s;
  };
  const double s0 = 1e-4;
  shift_bias(s0);
  const double rise = cost() - c0;
  ASSERT_GT(rise, 0);
  shift_bias(s0 * (std::sqrt(2.0 / rise) - 1.0));
  const Eigen::VectorXd off = FactorGradient(*cov_.factor, eg);
  const auto corrected_off = ScoreTests(cov_, off, Candidates(), held);
  CovarianceResult moved = cov_;
  for (const auto& [name, o] : moved.offsets)
    moved.gradient.segment(o, moved.tangent_sizes.at(name)) = off.segment(cov_.factor->Offset(name), moved.tangent_sizes.at(name));
  const auto plain_off = ScoreTests(moved, Candidates());
  double largest_plain_change = 0;
  for (size_t i = 0; i < plain.size(); ++i) {
    EXPECT_NEAR(corrected_off[i].statistic, corrected[i].statistic, 0.01 * corrected[i].statistic + 0.1) << plain[i].effect;
    largest_plain_change = std::max(largest_plain_change, std::abs(plain_off[i].statistic - plain[i].statistic));
  }
  EXPECT_GT(largest_plain_change, 1.0);  // the case the correction is for
}

// Residual analysis: the causes that are not model extensions, and the physical signature of an
// unmodelled effect.
class ResidualAnalysisTest : public DiscoveryTest {
 protected:
  ResidualAnalysis Analyze(Dataset d, const std::string& profile = "sim") {
    // With the profile's noise model, as discovery analyses it (estimated noise levels would
    // correct the wrong densities these tests hide before the analysis could name them).
    Profile p = LoadProfile(kProfiles + "discover/" + profile + ".yaml");
    p.estimation.estimate_noise = false;
    const auto fit = FitCalibration(d, p, registry_, {});
    return AnalyzeResiduals(*fit->problem, d.imu);
  }
  static bool Has(const ResidualAnalysis& a, const std::string& cause, const std::string& sensor) {
    for (const auto& f : a.findings)
      if (f.cause == cause && f.sensor == sensor) return true;
    return false;
  }
  Dataset Null() { return Simulate(LoadScenario(kProfiles + "scenarios/effects/none.yaml"), registry_, 0, nullptr); }
};

TEST_F(ResidualAnalysisTest, CorrectNoiseModelHasUnitPowerAboveTheSplineBandwidthAndNoFindings) {
  const ResidualAnalysis a = Analyze(Null());
  EXPECT_TRUE(a.findings.empty()) << a.findings.front().detail;
  // The upper band averages about 1500 periodogram values (about 700 independent with the Hann
  // window's overlap): its mean has a standard deviation of about 0.04 around 1.
  for (const char* sensor : {"gyroscope", "accelerometer"})
    for (const char* axis : {"x", "y", "z"}) {
      const AxisResiduals* ax = a.Find(sensor, axis);
      ASSERT_NE(ax, nullptr);
      EXPECT_NEAR(ax->high_band_power, 1.0, 0.1) << sensor << " " << axis;
      EXPECT_EQ(ax->outliers, 0);
    }
  EXPECT_NEAR(a.Find("reprojection", "u")->normalized_rms, 1.0, 0.05);
}

TEST_F(ResidualAnalysisTest, WrongNoiseDensitiesAreNamed) {
  Dataset d = Null();
  d.imu.noise.gyroscope_noise_density /= 3;  // optimistic: the real noise is 3 times larger
  d.imu.noise.accelerometer_noise_density *= 3;  // pessimistic
  const ResidualAnalysis a = Analyze(d);
  EXPECT_TRUE(Has(a, "noise-model-optimistic", "gyroscope"));
  EXPECT_TRUE(Has(a, "noise-model-pessimistic", "accelerometer"));
  EXPECT_FALSE(Has(a, "noise-model-optimistic", "reprojection") || Has(a, "noise-model-pessimistic", "reprojection"));
}

TEST_F(ResidualAnalysisTest, OutliersAreNamed) {
  Dataset d = Null();
  for (size_t i = 100; i < d.imu.samples.size(); i += d.imu.samples.size() / 30) d.imu.samples[i].accel.y() += 2.0;
  const ResidualAnalysis a = Analyze(d);
  EXPECT_TRUE(Has(a, "outliers", "accelerometer"));
  EXPECT_FALSE(Has(a, "outliers", "gyroscope"));
}

TEST_F(ResidualAnalysisTest, UnmodelledAxisDisplacementCorrelatesWithAngularAcceleration) {
  const Dataset d = Simulate(LoadScenario(kProfiles + "scenarios/effects/accel-axis-displacement.yaml"), registry_, 0, nullptr);
  auto explained = [](const ResidualAnalysis& a, const std::string& axis) {
    for (const auto& c : a.Find("accelerometer", axis)->correlations)
      if (c.signal == "angular acceleration") return c;
    return SignalCorrelation{};
  };
  const ResidualAnalysis basic = Analyze(d);
  const SignalCorrelation y = explained(basic, "y");
  EXPECT_GT(y.r2, 0.01);
  EXPECT_LT(y.log10_p, -10);
  EXPECT_NE(DescribeCorrelations(basic, "accelerometer").find("angular acceleration"), std::string::npos);
  // With the displacement modelled the relation is gone (no more than chance: r2 ~ 3 / n).
  const auto fit = FitCalibration(d, LoadProfile(kProfiles + "effects/accel-axis-displacement.yaml"), registry_, {});
  const ResidualAnalysis modelled = AnalyzeResiduals(*fit->problem, d.imu);
  EXPECT_LT(explained(modelled, "y").r2, 0.002);
}

// Watching a run: every discovery step arrives as it is decided, with its candidates, the same as
// in the result; every solver iteration with its cost, which Levenberg-Marquardt and the
// Gauss-Newton refits only accept when it does not rise (simulated: two hidden IMU effects).
TEST(StepEvents, DiscoveryStepsAndSolverIterationsArriveAsTheRunGoes) {
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  const std::string profiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";
  const Dataset d = Simulate(LoadScenario(profiles + "scenarios/effects/two-effects.yaml"), registry, 0, nullptr);
  std::vector<DiscoveryStep> steps;
  std::vector<IterationEvent> iterations;
  RunCallbacks cb;
  cb.discovery_step = [&](const DiscoveryStep& st) { steps.push_back(st); };
  cb.iteration = [&](const IterationEvent& e) { iterations.push_back(e); };
  const DiscoveryResult r = Discover(d, LoadProfile(profiles + "discover/sim.yaml"), registry, DiscoveryOptions{}, cb);
  ASSERT_EQ(steps.size(), r.steps.size());
  for (size_t k = 0; k < steps.size(); ++k) {
    EXPECT_EQ(steps[k].accepted, r.steps[k].accepted) << "step " << k + 1;
    ASSERT_EQ(steps[k].candidates.size(), r.steps[k].candidates.size()) << "step " << k + 1;
    for (size_t c = 0; c < steps[k].candidates.size(); ++c) {
      EXPECT_EQ(steps[k].candidates[c].effect, r.steps[k].candidates[c].effect);
      EXPECT_EQ(steps[k].candidates[c].statistic, r.steps[k].candidates[c].statistic);
    }
  }
  EXPECT_GE(std::count_if(steps.begin(), steps.end(), [](const DiscoveryStep& st) { return !st.accepted.empty(); }), 2);
  // Both solvers report; within each run of one solver's iterations (numbered 0 or 1 onwards) the
  // cost never rises.
  ASSERT_FALSE(iterations.empty());
  bool lm = false, gauss_newton = false;
  for (size_t k = 0; k < iterations.size(); ++k) {
    lm |= iterations[k].solver == "levenberg-marquardt";
    gauss_newton |= iterations[k].solver == "fixed-information";
    const bool continues = k > 0 && iterations[k].solver == iterations[k - 1].solver &&
                           iterations[k].iteration == iterations[k - 1].iteration + 1;
    if (continues) EXPECT_LE(iterations[k].cost, iterations[k - 1].cost * (1 + 1e-12)) << iterations[k].solver;
  }
  EXPECT_TRUE(lm);
  EXPECT_TRUE(gauss_newton);
}

}  // namespace
}  // namespace vical

// Model discovery on simulated data: each effect of ../shared/formats.md hidden alone at a
// realistic magnitude is found first from the basic model, its parameters are recovered, and the
// measured gain is significant; two hidden effects are both found; a null dataset yields none.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>

#include "core/diagnostics/residual_analysis.h"
#include "core/diagnostics/statistics.h"
#include "core/pipeline/discovery.h"
#include "core/simulation/simulator.h"
#include "core/simulation/study.h"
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
  // The final model recovers the hidden parameters within 4 sigma.
  std::vector<std::string> names;
  std::vector<double> errors, sigmas;
  CompareImuIntrinsics(r.final_report, truth, &names, &errors, &sigmas);
  ASSERT_FALSE(names.empty());
  for (size_t i = 0; i < names.size(); ++i)
    EXPECT_LE(std::abs(errors[i]), 4 * sigmas[i]) << names[i] << " error " << errors[i] << " sigma " << sigmas[i];
  // The extrinsics are consistent with the truth again.
  std::vector<double> e, s;
  CompareToTruth(r.final_report, truth, &e, &s);
  for (size_t i = 0; i < e.size(); ++i) EXPECT_LE(std::abs(e[i]), 4 * s[i]) << StudyParameterNames()[i];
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

TEST_F(DiscoveryTest, NullDatasetYieldsNoCause) {
  SimulationTruth truth;
  const DiscoveryResult r = Run("none", "sim", &truth);
  EXPECT_TRUE(r.causes.empty()) << FormatDiscoverySummary(r);
  ASSERT_EQ(r.steps.size(), 1u);
  EXPECT_EQ(r.steps[0].candidates.size(), 5u);
  EXPECT_TRUE(r.steps[0].accepted.empty());
  // discovery.json is written with the formats.md keys.
  testing::TempDir dir;
  WriteDiscoveryJson(r, (dir.path() / "discovery.json").string());
  std::ifstream in(dir.path() / "discovery.json");
  const std::string json((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* key : {"\"steps\"", "\"candidates\"", "\"statistic\"", "\"dof\"", "\"p_value\"", "\"predicted_gain\"",
                          "\"accepted\": null", "\"causes\": []", "\"final\""})
    EXPECT_NE(json.find(key), std::string::npos) << key;
}

// Residual analysis: the causes that are not model extensions, and the physical signature of an
// unmodelled effect.
class ResidualAnalysisTest : public DiscoveryTest {
 protected:
  ResidualAnalysis Analyze(Dataset d, const std::string& profile = "sim") {
    const auto fit = FitCalibration(d, LoadProfile(kProfiles + "discover/" + profile + ".yaml"), registry_, {});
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

}  // namespace
}  // namespace vical

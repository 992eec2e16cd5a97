// Model discovery on simulated data: each effect of ../shared/formats.md hidden alone at a
// realistic magnitude is found first from the basic model, its parameters are recovered, and the
// measured gain is significant; two hidden effects are both found; a null dataset yields none.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>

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

}  // namespace
}  // namespace vical

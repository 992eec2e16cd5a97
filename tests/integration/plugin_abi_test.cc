// The out-of-tree plugin path: an example plugin built as its own shared library is loaded from a
// plugin path and used; wrong versions and bad files are refused with the file named.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/pipeline/controller.h"
#include "core/pipeline/plugin_abi.h"
#include "core/simulation/simulator.h"
#include "core/util/error.h"
#include "plugins/register_builtins.h"

namespace vical {
namespace {

using ::testing::HasSubstr;

TEST(PluginAbi, LoadsAnOutOfTreePluginFromAPluginPath) {
  PluginRegistry r;
  RegisterBuiltinPlugins(&r);
  const auto loaded = LoadPluginPath(VICAL_EXAMPLE_PLUGIN_DIR, &r);
  ASSERT_EQ(loaded.size(), 1u);
  ASSERT_TRUE(r.Has(PluginKind::kTarget, "example-dot-grid"));
  KalibrTarget t;
  t.target_type = "example-dot-grid";
  t.values = {{"rows", 3}, {"cols", 4}, {"spacing", 0.05}};
  const TargetPtr target = r.CreateTarget(t);
  EXPECT_EQ(target->num_points(), 12);
  EXPECT_NEAR(target->Point(5).x(), 0.05, 1e-15);
  bool listed = false;
  for (const auto& info : r.List())
    if (info.name == "example-dot-grid") listed = info.origin == loaded[0];
  EXPECT_TRUE(listed);
}

TEST(PluginAbi, RefusesAnotherApiVersion) {
  PluginRegistry r;
  try {
    LoadPluginLibrary(VICAL_WRONG_VERSION_PLUGIN, &r);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(std::string("plugin ") + VICAL_WRONG_VERSION_PLUGIN + ": refused plugin API version " + std::to_string(kPluginApiVersion)));
  }
}

TEST(PluginAbi, NamesMissingFilesAndLibrariesWithoutEntryPoint) {
  PluginRegistry r;
  EXPECT_THROW(LoadPluginLibrary("/nonexistent/libnothing.so", &r), Error);
  try {
    LoadPluginLibrary(VICAL_NOT_A_PLUGIN, &r);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("no entry point 'vical_plugin_register'"));
  }
  EXPECT_THAT([&] {
    try {
      LoadPluginPath("/nonexistent-dir", &r);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  }(), HasSubstr("'/nonexistent-dir' is not a directory"));
}

std::string LoadError(const std::string& path, PluginRegistry* r) {
  try {
    LoadPluginLibrary(path, r);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// Sensor plugins (examples/plugin/bad_sensor_plugin.cc) vical refuses, each with the plugin's file.
TEST(PluginAbi, RefusesASensorWhoseStreamsClashWithTheBuiltInOnes) {
  PluginRegistry r;
  RegisterBuiltinPlugins(&r);
  const std::string e = LoadError(VICAL_BAD_SENSOR_PLUGIN_1, &r);
  EXPECT_THAT(e, HasSubstr(VICAL_BAD_SENSOR_PLUGIN_1));
  EXPECT_THAT(e, HasSubstr("its stream prefix 'imu' clashes with the built-in streams imu0, imu1"));
  EXPECT_FALSE(r.Has(PluginKind::kSensor, "bad-scalar"));
  // The registry is usable after the refusal, and loads plugins as the built-in origin again.
  EXPECT_EQ(r.Origin(PluginKind::kImuModel, "basic"), "built-in");
}

TEST(PluginAbi, RefusesASensorBuiltForAnotherApiVersion) {
  PluginRegistry r;
  const std::string e = LoadError(VICAL_BAD_SENSOR_PLUGIN_3, &r);
  EXPECT_THAT(e, HasSubstr(std::string("plugin ") + VICAL_BAD_SENSOR_PLUGIN_3 + ": refused plugin API version " +
                           std::to_string(kPluginApiVersion)));
  EXPECT_FALSE(r.Has(PluginKind::kSensor, "bad-scalar"));
}

TEST(PluginAbi, RefusesASensorFactorOnAParameterBlockThatIsNoVariable) {
  PluginRegistry r;
  RegisterBuiltinPlugins(&r);
  ASSERT_EQ(LoadError(VICAL_BAD_SENSOR_PLUGIN_2, &r), "");
  Scenario sc = LoadScenario(std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/paper-2013.yaml");
  sc.duration_s = 8;
  ScenarioSensor s;
  s.type = "bad-scalar";
  s.rate_hz = 10;
  sc.sensors.push_back(s);
  const Dataset d = Simulate(sc, r, 0, nullptr);
  ASSERT_EQ(d.sensors.size(), 1u);
  EXPECT_EQ(d.sensors[0].name, "scalar0");
  try {
    CalibrateDataset(d, Profile(), r, {});
    FAIL() << "a factor on an undeclared block was accepted";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(VICAL_BAD_SENSOR_PLUGIN_2));
    EXPECT_THAT(e.what(), HasSubstr("its factor 'scalar0.scalar' of stream 'scalar0' has a parameter block (1 of 1) that is "
                                    "no variable of the graph"));
  }
}

}  // namespace
}  // namespace vical

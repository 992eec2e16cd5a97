// The out-of-tree plugin path: an example plugin built as its own shared library is loaded from a
// plugin path and used; wrong versions and bad files are refused with the file named.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/pipeline/plugin_abi.h"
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

}  // namespace
}  // namespace vical

// The command line: its own parsing (numbers are checked whole, and a bad one is named by its
// option) and its command table.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "app/commands.h"
#include "core/util/error.h"

namespace vical {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(CommandLine, NumbersParseWhole) {
  EXPECT_DOUBLE_EQ(ParseDouble("0.01", "--alpha"), 0.01);
  EXPECT_DOUBLE_EQ(ParseDouble("-2.5e-3", "--x"), -2.5e-3);
  EXPECT_EQ(ParseInt("20", "--trials"), 20);
  EXPECT_EQ(ParseInt("-3", "--n"), -3);
}

TEST(CommandLine, BadNumbersNameTheOptionAndTheText) {
  EXPECT_THAT(ErrorOf([] { ParseDouble("x", "--alpha"); }), HasSubstr("--alpha: expected a number, got 'x'"));
  EXPECT_THAT(ErrorOf([] { ParseDouble("0.01x", "--alpha"); }), HasSubstr("got '0.01x'"));
  EXPECT_THAT(ErrorOf([] { ParseDouble("", "--alpha"); }), HasSubstr("--alpha"));
  EXPECT_THAT(ErrorOf([] { ParseInt("2.5", "--trials"); }), HasSubstr("--trials: expected a whole number, got '2.5'"));
  EXPECT_THAT(ErrorOf([] { ParseInt("99999999999", "--trials"); }), HasSubstr("--trials"));
  // Through the commands: the option named, not "stod".
  EXPECT_THAT(ErrorOf([] { RunCommandLine({"discover", "--data", "/nonexistent", "--out", "/tmp/x", "--alpha", "x"}); }),
              HasSubstr("--alpha: expected a number"));
  EXPECT_THAT(ErrorOf([] { RunCommandLine({"study", "--scenario", std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/effects/none.yaml",
                                            "--trials", "2x"}); }),
              HasSubstr("--trials: expected a whole number, got '2x'"));
}

TEST(CommandLine, ArgsGiveFallbacksAndNumbers) {
  const Args a = ParseArgs({"--trials", "7", "--alpha", "0.5", "--quiet"}, {"--trials", "--alpha", "--out"}, {"--quiet"}, "t");
  EXPECT_EQ(a.GetInt("--trials", 1), 7);
  EXPECT_DOUBLE_EQ(a.GetDouble("--alpha", 0.01), 0.5);
  EXPECT_DOUBLE_EQ(a.GetDouble("--missing", 0.25), 0.25);
  EXPECT_TRUE(a.Has("--quiet"));
}

}  // namespace
}  // namespace vical

// The command table: usage (`vical --help`), dispatch and `vical plugins` read the one registry,
// and the README's command list follows it. The binary is run as a user runs it.
namespace vical {
namespace {

struct ShellRun {
  std::string out;  // stdout, with stderr after it where asked
  int status = -1;
};

ShellRun Shell(const std::string& command) {
  ShellRun r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;) r.out.append(buf, n);
  const int status = pclose(pipe);
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream is(text);
  for (std::string l; std::getline(is, l);) lines.push_back(l);
  return lines;
}

// Help lists each command as "  NAME  options", its description on the next line, indented further.
std::set<std::string> CommandsInHelp(const std::string& help) {
  std::set<std::string> names;
  for (const std::string& l : Lines(help))
    if (l.size() > 3 && l.compare(0, 2, "  ") == 0 && l[2] != ' ') names.insert(l.substr(2, l.find(' ', 2) - 2));
  return names;
}

// `vical plugins` prints "KIND NAME DESCRIPTION", one plugin per line.
std::set<std::string> CommandsInPluginList(const std::string& list) {
  std::set<std::string> names;
  for (const std::string& l : Lines(list)) {
    std::istringstream is(l);
    std::string kind, name;
    if (is >> kind >> name && kind == "command") names.insert(name);
  }
  return names;
}

// The commands of the README's first shell block under "## Using it": "build/app/vical NAME ...".
std::set<std::string> CommandsInReadme() {
  std::ifstream in(std::string(VICAL_SOURCE_DIR) + "/README.md");
  std::set<std::string> names;
  bool section = false, block = false;
  for (std::string l; std::getline(in, l);) {
    if (l.rfind("## ", 0) == 0) section = l == "## Using it";
    if (!section) continue;
    if (l.rfind("```", 0) == 0) {
      if (block) break;
      block = true;
      continue;
    }
    const std::string prefix = "build/app/vical ";
    if (block && l.rfind(prefix, 0) == 0) {
      std::istringstream is(l.substr(prefix.size()));
      std::string name;
      is >> name;
      names.insert(name);
    }
  }
  return names;
}

std::set<std::string> Registered() {
  unsetenv("VICAL_PLUGIN_PATH");
  PluginRegistry r;
  SetUpRegistry(&r, {});
  std::set<std::string> names;
  for (const Command& c : r.Commands()) names.insert(c.name);
  return names;
}

const std::string kVical = std::string("env -u VICAL_PLUGIN_PATH ") + VICAL_BINARY;

TEST(CommandTable, EveryRegisteredCommandIsInHelpAndInThePluginList) {
  const std::set<std::string> registered = Registered();
  EXPECT_TRUE(registered.count("calibrate") && registered.count("detect") && registered.count("plugins"));
  const ShellRun help = Shell(kVical + " --help");
  EXPECT_EQ(help.status, 0);
  EXPECT_EQ(CommandsInHelp(help.out), registered) << help.out;
  const ShellRun plugins = Shell(kVical + " plugins");
  EXPECT_EQ(plugins.status, 0);
  EXPECT_EQ(CommandsInPluginList(plugins.out), registered) << plugins.out;
#ifdef VICAL_HAVE_LCM
  EXPECT_TRUE(registered.count("ingest") && registered.count("publish") && registered.count("log-info"));
#endif
#ifdef VICAL_HAVE_ROSBAG
  EXPECT_TRUE(registered.count("convert"));
#endif
}

TEST(CommandTable, ReadmeListsTheCommandsOfHelp) {
  const std::set<std::string> registered = Registered();
  const std::set<std::string> readme = CommandsInReadme();
  for (const std::string& c : registered) EXPECT_TRUE(readme.count(c)) << "README's command list lacks " << c;
  // Commands of optional plugins are in the README even where this build lacks them.
  std::set<std::string> optional;
#ifndef VICAL_HAVE_LCM
  optional.insert({"ingest", "publish", "log-info"});
#endif
#ifndef VICAL_HAVE_ROSBAG
  optional.insert("convert");
#endif
  for (const std::string& c : readme)
    EXPECT_TRUE(registered.count(c) || optional.count(c)) << "README lists '" << c << "', which vical does not have";
}

TEST(CommandTable, DetectOffersTheOptionsOfItsRegisteredOutputs) {
  unsetenv("VICAL_PLUGIN_PATH");
  PluginRegistry r;
  SetUpRegistry(&r, {});
  const std::string usage = Usage(r);
  const std::string detect = usage.substr(usage.find("  detect "), usage.find('\n', usage.find("  detect ")) -
                                                                          usage.find("  detect "));
  int with_options = 0;
  for (const auto& [name, output] : r.DetectionOutputs()) {
    if (output.usage.empty()) continue;
    ++with_options;
    EXPECT_THAT(detect, HasSubstr(output.usage)) << name;
    for (const auto& o : output.value_options) EXPECT_THAT(output.usage, HasSubstr(o));
    for (const auto& o : output.flag_options) EXPECT_THAT(output.usage, HasSubstr(o));
  }
  EXPECT_GE(with_options, 1);  // the overlays
  // An option of no output is refused, naming the valid ones (the outputs' among them).
  EXPECT_THAT(ErrorOf([] { RunCommandLine({"detect", "--out", "/tmp/x", "--overlay", "3"}); }),
              HasSubstr("unknown option '--overlay' for 'detect' (valid: "));
  EXPECT_THAT(ErrorOf([] { RunCommandLine({"detect", "--out", "/tmp/x", "--overlay", "3"}); }), HasSubstr("--video"));
}

TEST(CommandTable, APluginsCommandIsListedAndRuns) {
  const std::string with_plugin = std::string("VICAL_PLUGIN_PATH=") + VICAL_EXAMPLE_PLUGIN_DIR + " " + VICAL_BINARY;
  EXPECT_TRUE(CommandsInHelp(Shell(with_plugin + " --help").out).count("dot-grid-points"));
  const ShellRun plugins = Shell(with_plugin + " plugins");
  EXPECT_TRUE(CommandsInPluginList(plugins.out).count("dot-grid-points")) << plugins.out;
  EXPECT_THAT(plugins.out, HasSubstr(VICAL_EXAMPLE_PLUGIN_DIR));  // its origin
  const ShellRun run = Shell(with_plugin + " dot-grid-points 2 3 0.1");
  EXPECT_EQ(run.status, 0);
  EXPECT_THAT(run.out, HasSubstr("\n5 0.200000 0.100000 0.000000\n")) << run.out;
  // Also through --plugin-path on the command line, which main reads before dispatching.
  EXPECT_EQ(Shell(kVical + " dot-grid-points 2 3 0.1 --plugin-path " + VICAL_EXAMPLE_PLUGIN_DIR + " >/dev/null").status,
            0);
  EXPECT_EQ(Shell(kVical + " dot-grid-points 2 3 0.1 >/dev/null 2>&1").status, 2);  // without the plugin: unknown
}

TEST(CommandTable, UnknownCommandsAndNoCommandAreUsageErrors) {
  const ShellRun none = Shell(kVical + " 2>&1");
  EXPECT_EQ(none.status, 2);
  EXPECT_THAT(none.out, HasSubstr("usage: vical <command>"));
  const ShellRun unknown = Shell(kVical + " calibrat 2>&1");
  EXPECT_EQ(unknown.status, 2);
  EXPECT_THAT(unknown.out, HasSubstr("unknown command 'calibrat'"));
  EXPECT_THAT(unknown.out, HasSubstr("  calibrate "));
}

// app/ reaches the plugins through the registry: the one plugins header it includes is the
// layer's entry point.
TEST(CommandTable, AppIncludesNoPluginHeaderButTheLayersEntryPoint) {
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(VICAL_SOURCE_DIR) + "/app")) {
    if (e.path().extension() != ".cc" && e.path().extension() != ".h") continue;
    ++files;
    std::ifstream in(e.path());
    int line_no = 0;
    for (std::string l; std::getline(in, l);) {
      ++line_no;
      if (l.rfind("#include \"plugins/", 0) == 0)
        EXPECT_EQ(l.substr(0, l.find('"', 10) + 1), "#include \"plugins/all_plugins.h\"")
            << e.path() << ":" << line_no;
    }
  }
  EXPECT_GE(files, 3);
}

}  // namespace
}  // namespace vical

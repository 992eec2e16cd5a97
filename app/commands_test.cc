// The command line: its own parsing (numbers are checked whole, and a bad one is named by its
// option) and its command table.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "app/batch_command.h"
#include "app/commands.h"
#include "app/version.h"
#include "core/cli/args.h"
#include "core/io/kalibr_yaml.h"
#include "core/pipeline/plugin_abi.h"
#include "core/pipeline/results_reader.h"
#include "core/util/error.h"
#include "tests/support/temp_dir.h"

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
  const Args a = ParseCommandLine("t", {{"--trials", "N", ""}, {"--alpha", "A", ""}, {"--out", "DIR", ""}, {"--quiet", "", ""}},
                                  {"--trials", "7", "--alpha", "0.5", "--quiet"});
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
  const size_t at = usage.find("  detect ");
  ASSERT_NE(at, std::string::npos);
  const std::string detect = usage.substr(at, usage.find('\n', at) - at);
  int offered = 0;
  for (const auto& [name, output] : r.DetectionOutputs())
    for (const CommandOption& o : output.options) {
      ++offered;
      EXPECT_THAT(detect, HasSubstr(o.name)) << name;
      EXPECT_THAT(Shell(kVical + " detect --help").out, HasSubstr(o.help)) << name;
    }
  EXPECT_GE(offered, 2);  // the overlays' --overlays and --video
  // An option of no output is refused, naming the valid ones (the outputs' among them) and the
  // one probably meant.
  const std::string e = ErrorOf([] { RunCommandLine({"detect", "--out", "/tmp/x", "--overlay", "3"}); });
  EXPECT_THAT(e, HasSubstr("unknown option '--overlay' for 'detect' (valid: "));
  EXPECT_THAT(e, HasSubstr("--video"));
  EXPECT_THAT(e, HasSubstr("did you mean --overlays?"));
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

// `vical report` on a folder without results names what it looks for; --pdf without a Chromium on
// PATH says what to install and keeps report.html.
TEST(CommandTable, ReportNamesWhatIsMissing) {
  testing::TempDir dir;
  const ShellRun empty = Shell(kVical + " report " + dir.path().string() + " 2>&1");
  EXPECT_NE(empty.status, 0);
  EXPECT_THAT(empty.out, HasSubstr("nothing to report"));
  const ShellRun sim = Shell(kVical + " simulate --scenario " + std::string(VICAL_SOURCE_DIR) +
                             "/profiles/scenarios/paper-2013.yaml --duration 12 --out " + (dir.path() / "data").string() +
                             " >/dev/null 2>&1 && " + kVical + " calibrate --quiet --data " + (dir.path() / "data").string() +
                             " --out " + (dir.path() / "out").string() + " >/dev/null 2>&1");
  ASSERT_EQ(sim.status, 0);
  ASSERT_TRUE(std::filesystem::exists(dir.path() / "out" / "report.html"));
  std::filesystem::remove(dir.path() / "out" / "report.html");
  const ShellRun pdf = Shell("env -u VICAL_PLUGIN_PATH PATH=/nonexistent " + std::string(VICAL_BINARY) + " report " +
                             (dir.path() / "out").string() + " --pdf 2>&1");
  EXPECT_NE(pdf.status, 0);
  EXPECT_THAT(pdf.out, HasSubstr("--pdf needs a headless Chromium"));
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "out" / "report.html")) << "drawn again before the PDF was tried";
}

// Every command answers --help with its usage, every option with its help, and an example that
// parses with the command's own options.
TEST(CommandTable, EveryCommandAnswersHelpWithItsOptionsAndAnExample) {
  unsetenv("VICAL_PLUGIN_PATH");
  PluginRegistry r;
  SetUpRegistry(&r, {});
  for (const Command& c : r.Commands()) {
    SCOPED_TRACE(c.name);
    const ShellRun help = Shell(kVical + " " + c.name + " --help");
    EXPECT_EQ(help.status, 0);
    EXPECT_EQ(help.out.rfind("usage: vical " + c.name + " ", 0), 0u) << help.out;
    EXPECT_THAT(help.out, HasSubstr(c.description));
    const std::vector<CommandOption> options = OptionsOf(c, r);
    for (const CommandOption& o : options) {
      EXPECT_THAT(help.out, HasSubstr(std::string("  ") + (o.name == "--help" ? "-h, " : "") + o.name)) << o.name;
      EXPECT_THAT(help.out, HasSubstr(o.help)) << o.name;
    }
    ASSERT_THAT(help.out, HasSubstr("\nexample:\n  vical " + c.name + " "));
    std::istringstream words(c.example);
    std::vector<std::string> argv;
    for (std::string w; words >> w && w[0] != '>' && w[0] != '|';) argv.push_back(w);  // up to a redirection
    ASSERT_GE(argv.size(), 2u);
    EXPECT_NO_THROW(ParseCommandLine(c.name, options, std::vector<std::string>(argv.begin() + 2, argv.end())))
        << c.example;
  }
}

TEST(CommandTable, VersionNamesTheReleaseTheCommitAndTheOptionalParts) {
  const ShellRun v = Shell(kVical + " --version");
  EXPECT_EQ(v.status, 0);
  EXPECT_THAT(v.out, HasSubstr("vical " + std::string(kVicalVersion) + " (commit "));
  EXPECT_THAT(v.out, HasSubstr("plugin API " + std::to_string(kPluginApiVersion)));
#ifdef VICAL_HAVE_ROSBAG
  EXPECT_THAT(v.out, HasSubstr("rosbag yes"));
#else
  EXPECT_THAT(v.out, HasSubstr("rosbag no"));
#endif
#ifdef VICAL_HAVE_LCM
  EXPECT_THAT(v.out, HasSubstr("LCM yes"));
#else
  EXPECT_THAT(v.out, HasSubstr("LCM no"));
#endif
  // The commit is one of this repository's (the binary may predate the newest commit).
  std::string commit = kVicalCommit;
  if (commit == "unknown") GTEST_SKIP() << "built outside a git checkout";
  commit = commit.substr(0, commit.find('-'));
  EXPECT_EQ(Shell(std::string("git -C ") + VICAL_SOURCE_DIR + " merge-base --is-ancestor " + commit + " HEAD").status, 0)
      << commit;
}

// The completion script as bash runs it: COMP_WORDS and COMP_CWORD set, then its function.
std::string Complete(const std::string& vical, const std::string& words, int cword) {
  const std::string script = "eval \"$(" + vical + " completion bash)\"; COMP_WORDS=(" + words + "); COMP_CWORD=" +
                             std::to_string(cword) + "; _vical; printf '%s\\n' \"${COMPREPLY[@]}\"";
  std::string quoted;
  for (char c : script) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return Shell("bash -c '" + quoted + "'").out;
}

TEST(CommandTable, BashCompletesCommandsOptionsAndFiles) {
  const std::string vical = std::string(VICAL_BINARY);
  unsetenv("VICAL_PLUGIN_PATH");
  EXPECT_EQ(Complete(vical, vical + " cal", 1), "calibrate\ncalibrate-cameras\n");
  EXPECT_EQ(Complete(vical, vical + " calibrate-", 1), "calibrate-cameras\n");
  EXPECT_THAT(Complete(vical, vical + " \"\"", 1), HasSubstr("discover\n"));
  EXPECT_EQ(Complete(vical, vical + " detect --ov", 2), "--overlays\n");  // a detection output's option
  EXPECT_EQ(Complete(vical, vical + " calibrate --data x --re", 4), "--redetect\n");
  // After an option that takes a value: file names.
  testing::TempDir tmp;
  std::ofstream((tmp.path() / "abc.yaml").string()) << "x";
  EXPECT_EQ(Complete(vical, vical + " calibrate --profile " + (tmp.path() / "ab").string(), 3),
            (tmp.path() / "abc.yaml").string() + "\n");
  // A plugin's command, as any other.
  setenv("VICAL_PLUGIN_PATH", VICAL_EXAMPLE_PLUGIN_DIR, 1);
  EXPECT_EQ(Complete(vical, vical + " dot", 1), "dot-grid-points\n");
  unsetenv("VICAL_PLUGIN_PATH");
}

TEST(CommandTable, UnknownNamesSuggestTheClosest) {
  EXPECT_EQ(ClosestMatch("--ot", {"--out", "--data"}), "--out");
  EXPECT_EQ(ClosestMatch("--overl", {"--overlays", "--video"}), "--overlays");
  EXPECT_EQ(ClosestMatch("calbrate", {"calibrate", "compare"}), "calibrate");
  EXPECT_EQ(ClosestMatch("--zzzzzz", {"--out", "--data"}), "");
  EXPECT_THAT(ErrorOf([] { RunCommandLine({"calibrate", "--dta", "x", "--out", "/tmp/x"}); }),
              HasSubstr("did you mean --data?"));
  EXPECT_THAT(Shell(kVical + " discovr 2>&1").out, HasSubstr("unknown command 'discovr'; did you mean 'discover'?"));
  // Missing required options and arguments are named.
  EXPECT_THAT(ErrorOf([] { RunCommandLine({"calibrate", "--data", "x"}); }), HasSubstr("--out is required"));
  EXPECT_THAT(ErrorOf([] { RunCommandLine({"profile", "check"}); }), HasSubstr("FILE is required"));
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

// `vical batch`: a manifest's datasets, each in its own process, failures recorded, shards.
namespace vical {
namespace {

namespace fs = std::filesystem;

class Batch : public ::testing::Test {
 protected:
  // Two short simulated rigs, one whose camchain is broken YAML; the manifest also names a folder
  // that does not exist.
  static void SetUpTestSuite() {
    static testing::TempDir dir;
    dir_ = &dir;
    const std::string scenario = std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/paper-2013.yaml";
    for (int i = 1; i <= 2; ++i)
      ASSERT_EQ(Shell(kVical + " simulate --scenario " + scenario + " --duration 6 --trial " + std::to_string(i) + " --out " +
                      (root() / ("rig-000" + std::to_string(i))).string() + " > /dev/null").status, 0);
    fs::copy(root() / "rig-0001", root() / "broken", fs::copy_options::recursive);
    std::ofstream(root() / "broken" / "camchain.yaml") << "cam0: [\n";
    std::ofstream(root() / "fleet.yaml") << "schema_version: 1\nrun: calibrate\ndatasets:\n  - rig-000*\n"
                                            "  - {path: broken, name: rig-broken}\n  - missing-rig\n";
  }
  static fs::path root() { return dir_->path(); }
  static ShellRun RunBatch(const std::string& out, const std::string& more = "") {
    return Shell(kVical + " batch --manifest " + (root() / "fleet.yaml").string() + " --out " + (root() / out).string() +
                 " --quiet " + more + " 2>&1");
  }
  static std::string Read(const fs::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  static testing::TempDir* dir_;
};
testing::TempDir* Batch::dir_ = nullptr;

TEST_F(Batch, EveryDatasetRunsAndTheFailuresAreRecordedWithTheirErrors) {
  const ShellRun r = RunBatch("all", "--jobs 2");
  EXPECT_EQ(r.status, kExitBatchFailures) << r.out;
  const fs::path out = root() / "all";
  for (const char* ok : {"rig-0001", "rig-0002"}) {
    EXPECT_TRUE(fs::exists(out / ok / "results.json")) << ok;
    EXPECT_THAT(Read(out / ok / "status.json"), ::testing::HasSubstr("\"status\": \"ok\"")) << ok;
    EXPECT_THAT(Read(out / ok / "report.html"), ::testing::HasSubstr("Output folder " + (out / ok).string()));
  }
  EXPECT_THAT(Read(out / "rig-broken" / "status.json"), ::testing::HasSubstr("broken/camchain.yaml:2: YAML syntax error"));
  EXPECT_THAT(Read(out / "missing-rig" / "status.json"), ::testing::HasSubstr("missing-rig: not a dataset folder"));
  const std::string table = Read(out / "batch.json");
  for (const char* name : {"rig-0001", "rig-0002", "rig-broken", "missing-rig"}) EXPECT_THAT(table, ::testing::HasSubstr(name));
  // The fleet table the batch merged at its end records both failures with their errors.
  const std::string fleet = Read(out / "fleet.json");
  EXPECT_THAT(fleet, ::testing::HasSubstr("broken/camchain.yaml:2: YAML syntax error"));
  EXPECT_THAT(fleet, ::testing::HasSubstr("missing-rig: not a dataset folder"));
  EXPECT_THAT(Read(out / "fleet.csv"), ::testing::HasSubstr("reprojection_px_rms"));
  for (const auto& e : fs::directory_iterator(out)) EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
}

TEST_F(Batch, ShardsAreDisjointCoverTheManifestAndGiveTheSameResults) {
  ASSERT_EQ(RunBatch("whole").status, kExitBatchFailures);
  std::set<std::string> seen;
  for (int i = 0; i < 3; ++i) {
    const std::string out = "sharded";
    RunBatch(out, "--shard " + std::to_string(i) + "/3");
    const std::string table = Read(root() / out / ("batch-shard-" + std::to_string(i) + "-of-3.json"));
    for (const char* name : {"rig-0001", "rig-0002", "rig-broken", "missing-rig"})
      if (table.find(std::string("\"") + name + "\"") != std::string::npos) EXPECT_TRUE(seen.insert(name).second) << name;
  }
  EXPECT_EQ(seen.size(), 4u);
  // The same calibration whichever process ran it: results.json equal in everything before its
  // "solver" block (estimates, sigmas, residuals, noise levels; the timings and memory follow it).
  auto estimates = [&](const fs::path& p) {
    const std::string s = Read(p);
    const size_t at = s.find("\"solver\"");
    EXPECT_NE(at, std::string::npos) << p;
    return s.substr(0, at);
  };
  EXPECT_EQ(estimates(root() / "whole" / "rig-0002" / "results.json"),
            estimates(root() / "sharded" / "rig-0002" / "results.json"));
  // The shards merged: the unsharded batch's fleet table, byte for byte.
  const ShellRun merge = Shell(kVical + " merge " + (root() / "sharded").string() + " 2>&1");
  EXPECT_EQ(merge.status, 0) << merge.out;
  EXPECT_THAT(merge.out, ::testing::HasSubstr("fleet of 4 rigs: 2 ran, 2 failed"));
  ASSERT_TRUE(fs::exists(root() / "whole" / "fleet.json"));
  EXPECT_EQ(Read(root() / "whole" / "fleet.json"), Read(root() / "sharded" / "fleet.json"));
  EXPECT_EQ(Read(root() / "whole" / "fleet.csv"), Read(root() / "sharded" / "fleet.csv"));
}

TEST_F(Batch, APreemptedRunsPartialFolderIsReplacedByTheRerun) {
  const fs::path out = root() / "preempted";
  fs::create_directories(out / ".partial-rig-0001-99999");
  std::ofstream(out / ".partial-rig-0001-99999" / "results.json") << "{";  // half written
  RunBatch("preempted", "--shard 0/4");  // rig-0001 only
  EXPECT_FALSE(fs::exists(out / ".partial-rig-0001-99999"));
  EXPECT_THAT(Read(out / "rig-0001" / "status.json"), ::testing::HasSubstr("\"ok\""));
}

TEST_F(Batch, BadManifestsAndShardsAreNamed) {
  auto run = [&](const std::string& manifest, const std::string& more = "") {
    std::ofstream(root() / "bad.yaml") << manifest;
    return Shell(kVical + " batch --manifest " + (root() / "bad.yaml").string() + " --out " + (root() / "bad").string() +
                 " " + more + " 2>&1");
  };
  EXPECT_THAT(run("schema_version: 1\ndatasets: [rig-0001]\nruns: calibrate\n").out,
              ::testing::HasSubstr("bad.yaml:3"));
  EXPECT_THAT(run("schema_version: 1\nrun: fly\ndatasets: [rig-0001]\n").out, ::testing::HasSubstr("run 'fly'"));
  EXPECT_THAT(run("schema_version: 1\ndatasets: [nothing-*]\n").out, ::testing::HasSubstr("matches nothing"));
  EXPECT_THAT(run("schema_version: 1\ndatasets: [rig-0001, {path: rig-0002, name: rig-0001}]\n").out,
              ::testing::HasSubstr("the name 'rig-0001'"));
  const ShellRun shard = run("schema_version: 1\ndatasets: [rig-0001]\n", "--shard 4/4");
  EXPECT_EQ(shard.status, 1);
  EXPECT_THAT(shard.out, ::testing::HasSubstr("--shard '4/4'"));
}

}  // namespace
}  // namespace vical

// examples/cluster: the Kubernetes Jobs carry what an Indexed Job needs and what `vical batch`
// needs (checked field by field against the batch/v1 Job schema's required parts; no cluster), the
// Slurm scripts parse and shard by the array index, the Dockerfile builds with the install script.
namespace vical {
namespace {

const std::string kCluster = std::string(VICAL_SOURCE_DIR) + "/examples/cluster/";

// The parts of the batch/v1 Job schema every Job must satisfy.
void ExpectAJob(const YAML::Node& job, const std::string& file) {
  SCOPED_TRACE(file);
  EXPECT_EQ(job["apiVersion"].as<std::string>(), "batch/v1");
  EXPECT_EQ(job["kind"].as<std::string>(), "Job");
  EXPECT_FALSE(job["metadata"]["name"].as<std::string>().empty());
  const YAML::Node pod = job["spec"]["template"]["spec"];
  ASSERT_TRUE(pod["containers"].IsSequence());
  ASSERT_GE(pod["containers"].size(), 1u);
  for (const auto& c : pod["containers"]) {
    EXPECT_FALSE(c["name"].as<std::string>().empty());
    EXPECT_FALSE(c["image"].as<std::string>().empty());
  }
  const std::string restart = pod["restartPolicy"].as<std::string>();
  EXPECT_TRUE(restart == "Never" || restart == "OnFailure") << "a Job's pods may not restart Always";
  for (const char* key : {"completions", "parallelism", "backoffLimit", "backoffLimitPerIndex"})
    if (job["spec"][key]) EXPECT_GE(job["spec"][key].as<int>(), 0) << key;
  std::set<std::string> volumes;
  for (const auto& v : pod["volumes"]) volumes.insert(v["name"].as<std::string>());
  for (const auto& c : pod["containers"])
    for (const auto& m : c["volumeMounts"]) EXPECT_TRUE(volumes.count(m["name"].as<std::string>())) << "mount of an undeclared volume";
}

TEST(Cluster, TheKubernetesJobsAreAnIndexedBatchAndItsMerge) {
  const YAML::Node fleet = YAML::LoadFile(kCluster + "kubernetes/fleet-job.yaml");
  ExpectAJob(fleet, "fleet-job.yaml");
  EXPECT_EQ(fleet["spec"]["completionMode"].as<std::string>(), "Indexed");
  const int shards = fleet["spec"]["completions"].as<int>();
  EXPECT_EQ(fleet["spec"]["template"]["spec"]["restartPolicy"].as<std::string>(), "Never")
      << "backoffLimitPerIndex needs restartPolicy Never";
  std::string cmd;
  for (const auto& x : fleet["spec"]["template"]["spec"]["containers"][0]["args"]) cmd += x.as<std::string>() + " ";
  EXPECT_THAT(cmd, ::testing::HasSubstr("vical batch "));
  EXPECT_THAT(cmd, ::testing::HasSubstr("--shard $JOB_COMPLETION_INDEX/" + std::to_string(shards) + " "));
  const YAML::Node merge = YAML::LoadFile(kCluster + "kubernetes/merge-job.yaml");
  ExpectAJob(merge, "merge-job.yaml");
  EXPECT_EQ(merge["spec"]["template"]["spec"]["containers"][0]["args"][0].as<std::string>(), "merge");
}

TEST(Cluster, TheSlurmScriptsParseAndShardByTheArrayIndex) {
  for (const char* f : {"slurm/fleet.sbatch", "slurm/merge.sbatch", "slurm/submit.sh"}) {
    const ShellRun r = Shell("bash -n " + kCluster + f + " 2>&1");
    EXPECT_EQ(r.status, 0) << f << ": " << r.out;
    EXPECT_EQ(::access((kCluster + f).c_str(), X_OK), 0) << f << " is not executable";
  }
  std::ifstream a(kCluster + "slurm/fleet.sbatch"), s(kCluster + "slurm/submit.sh");
  const std::string array((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
  const std::string submit((std::istreambuf_iterator<char>(s)), std::istreambuf_iterator<char>());
  EXPECT_THAT(array, ::testing::HasSubstr("--shard \"$SLURM_ARRAY_TASK_ID/$SHARDS\""));
  EXPECT_THAT(submit, ::testing::HasSubstr("--array=0-$((shards - 1))"));
  EXPECT_THAT(submit, ::testing::HasSubstr("--dependency=afterany:"));
}

TEST(Cluster, TheDockerfileBuildsOnDebian12WithTheInstallScript) {
  std::ifstream in(kCluster + "Dockerfile");
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);)
    if (!l.empty() && l[0] != '#') lines.push_back(l);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front(), "FROM debian:12");
  std::string all;
  for (const auto& l : lines) {
    const std::string instruction = l.substr(0, l.find(' '));
    EXPECT_TRUE(std::set<std::string>({"FROM", "RUN", "COPY", "WORKDIR", "ENTRYPOINT", "ENV"}).count(instruction)) << l;
    all += l + "\n";
  }
  EXPECT_THAT(all, ::testing::HasSubstr("RUN scripts/install-deps.sh core"));
  EXPECT_THAT(all, ::testing::HasSubstr("scripts/build.sh"));
  EXPECT_THAT(all, ::testing::HasSubstr("ENTRYPOINT [\"vical\"]"));
  // The scripts it runs are the repository's, executable.
  for (const char* script : {"scripts/install-deps.sh", "scripts/build.sh"})
    EXPECT_EQ(::access((std::string(VICAL_SOURCE_DIR) + "/" + script).c_str(), X_OK), 0) << script;
}

}  // namespace
}  // namespace vical

// `vical study --shard i/N` and `vical merge`: the table of the unsharded study, bit for bit.
namespace vical {
namespace {

TEST(StudyShards, FourShardsOfAFortyTrialStudyMergeToTheUnshardedTable) {
  testing::TempDir dir;
  const std::string scenario = (dir.path() / "short.yaml").string();
  ASSERT_EQ(Shell("sed 's/^duration_s:.*/duration_s: 6/' " + std::string(VICAL_SOURCE_DIR) +
                  "/profiles/scenarios/paper-2013.yaml > " + scenario).status, 0);
  const std::string study = kVical + " study --scenario " + scenario + " --trials 40 --out ";
  ASSERT_EQ(Shell(study + (dir.path() / "whole").string() + " > /dev/null 2>&1").status, 0);
  const std::string sharded = (dir.path() / "sharded").string();
  for (int i = 0; i < 4; ++i) {
    if (i == 3) {  // before the last shard ran: the merge names what is missing
      const ShellRun early = Shell(kVical + " merge " + sharded + " 2>&1");
      EXPECT_NE(early.status, 0);
      EXPECT_THAT(early.out, ::testing::HasSubstr("shard 3 of 4 is missing"));
    }
    ASSERT_EQ(Shell(study + sharded + " --shard " + std::to_string(i) + "/4 > /dev/null 2>&1").status, 0);
  }
  const ShellRun merge = Shell(kVical + " merge " + sharded + " 2>&1");
  ASSERT_EQ(merge.status, 0) << merge.out;
  auto read = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  EXPECT_EQ(read(dir.path() / "whole" / "study.txt"), read(dir.path() / "sharded" / "study.txt"));
  // study.json's rows (everything before the trials' own results, whose wall times differ).
  auto rows = [&](const fs::path& p) {
    const std::string s = read(p);
    return s.substr(0, s.find("\"trial_results\""));
  };
  EXPECT_EQ(rows(dir.path() / "whole" / "study.json"), rows(dir.path() / "sharded" / "study.json"));
  EXPECT_THAT(read(dir.path() / "whole" / "study.txt"), ::testing::HasSubstr("40 trials"));
}

// A rig from the command line (issue 14): --cameras calibrates the listed cameras jointly; the
// outputs carry every camera; a camera the data do not have is named.
TEST(RigCommandLine, CamerasOptionCalibratesTheRigJointly) {
  testing::TempDir dir;
  const std::string data = (dir.path() / "rig").string(), out = (dir.path() / "out").string();
  ASSERT_EQ(Shell(kVical + " simulate --scenario " + std::string(VICAL_SOURCE_DIR) +
                  "/profiles/scenarios/rig-stereo.yaml --duration 10 --out " + data + " > /dev/null")
                .status,
            0);
  const ShellRun run = Shell(kVical + " calibrate --data " + data + " --out " + out + " --cameras cam0,cam1 --quiet 2>&1");
  ASSERT_EQ(run.status, 0) << run.out;
  const ResultsFile r = ReadResultsJson(out + "/results.json");
  ASSERT_EQ(r.cameras.size(), 2u);
  EXPECT_EQ(r.cameras[1].name, "cam1");
  EXPECT_TRUE(r.cameras[1].has_T_cn_cnm1);
  const std::vector<KalibrCamera> chain = ReadKalibrCamchain(out + "/camchain-imucam.yaml");
  ASSERT_EQ(chain.size(), 2u);
  EXPECT_TRUE(chain[1].T_cam_imu && chain[1].timeshift_cam_imu && chain[1].T_cn_cnm1);
  std::ifstream summary(out + "/summary.txt");
  std::string first;
  std::getline(summary, first);
  EXPECT_THAT(first, HasSubstr("calibration of cam0, cam1 / imu0"));

  // compare and discover fit the whole rig in every model they try.
  ASSERT_EQ(Shell(kVical + " compare --data " + data + " --out " + out + "-compare --models basic,intrinsic --cameras cam0,cam1 "
                  "--quiet > /dev/null 2>&1").status,
            0);
  for (const char* model : {"basic", "intrinsic"})
    EXPECT_EQ(ReadResultsJson(out + "-compare/" + model + "/results.json").cameras.size(), 2u) << model;
  ASSERT_EQ(Shell(kVical + " discover --data " + data + " --out " + out + "-discover --cameras cam0,cam1 --quiet > /dev/null 2>&1")
                .status,
            0);
  EXPECT_EQ(ReadResultsJson(out + "-discover/final/results.json").cameras.size(), 2u);

  const ShellRun bad = Shell(kVical + " calibrate --data " + data + " --out " + out + "-bad --cameras cam0,cam7 --quiet 2>&1");
  EXPECT_EQ(bad.status, 1);
  EXPECT_THAT(bad.out, HasSubstr("no camera 'cam7' (cameras: cam0, cam1)"));
  const ShellRun twice = Shell(kVical + " calibrate --data " + data + " --out " + out + "-bad --cameras cam0,cam0 2>&1");
  EXPECT_EQ(twice.status, 1);
  EXPECT_THAT(twice.out, HasSubstr("--cameras: data.cameras: camera 'cam0' is listed twice"));
}

}  // namespace
}  // namespace vical

// A calibration killed at any moment (SIGKILL: no handler runs, nothing is cleaned up) never leaves
// a partial result: its folder has no results.json, or a complete one with complete files beside
// it. Half of the kills fall anywhere in the run, the other half the moment results.json appears
// in the folder.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <fcntl.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <thread>

#include "tests/support/temp_dir.h"

extern char** environ;

namespace vical {
namespace {

namespace fs = std::filesystem;

// Runs vical with `args`, output to /dev/null; SIGKILLs it after `kill_after_s` (negative: never)
// or as soon as `kill_when` says so. Returns true if it ran to its end.
bool RunVical(const std::vector<std::string>& args, double kill_after_s,
              const std::function<bool()>& kill_when = nullptr) {
  std::vector<std::string> argv_s = {VICAL_BINARY};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&files, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, VICAL_BINARY, &files, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  EXPECT_EQ(rc, 0);
  if (rc != 0) return false;
  int status = 0;
  if (kill_after_s >= 0) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(kill_after_s);
    while (std::chrono::steady_clock::now() < until && !(kill_when && kill_when())) {
      if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status);
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    kill(pid, SIGKILL);
  }
  waitpid(pid, &status, 0);
  return WIFEXITED(status);
}

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(KillTest, AKilledCalibrationLeavesNoPartialResult) {
  testing::TempDir tmp;
  const fs::path data = tmp.path() / "data";
  ASSERT_TRUE(RunVical({"simulate", "--scenario", std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/paper-2013.yaml",
                        "--out", data.string(), "--duration", "15"},
                       -1));
  const std::string profile = std::string(VICAL_SOURCE_DIR) + "/profiles/sim-paper-2013.yaml";
  auto calibrate = [&](const fs::path& out, double kill_after_s, const std::function<bool()>& kill_when = nullptr) {
    return RunVical({"calibrate", "--data", data.string(), "--out", out.string(), "--profile", profile, "--quiet"},
                    kill_after_s, kill_when);
  };
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(calibrate(tmp.path() / "whole", -1));
  const double whole_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(fs::exists(tmp.path() / "whole" / "results.json"));

  std::mt19937 rng(2026);
  int completed = 0, with_results = 0, temporaries = 0;
  for (int run = 0; run < 20; ++run) {
    const fs::path out = tmp.path() / ("run" + std::to_string(run));
    // The moment results.json appears (a fresh folder): a writer that creates the file before it
    // has written it is caught with a part of it.
    auto results_appeared = [&out] {
      std::error_code ec;
      return fs::exists(out / "results.json", ec);
    };
    const double f = std::uniform_real_distribution<double>(0.05, 1.0)(rng);
    if (run % 2 == 0) {
      if (run % 4 == 2) fs::copy(tmp.path() / "whole", out);  // a re-run over a complete result
      completed += calibrate(out, f * whole_s) ? 1 : 0;
    } else {
      completed += calibrate(out, 3 * whole_s + 5, results_appeared) ? 1 : 0;
    }
    if (!fs::exists(out)) continue;
    for (const auto& e : fs::directory_iterator(out)) {
      const std::string name = e.path().filename().string();
      if (name.find(".tmp.") != std::string::npos) ++temporaries;
    }
    if (!fs::exists(out / "results.json")) continue;
    ++with_results;
    // Complete and parseable (JSON is YAML), and the files of its run beside it.
    SCOPED_TRACE("run " + std::to_string(run) +
                 (run % 2 == 0 ? " killed after " + std::to_string(f * whole_s) + " s" : " killed when results.json appeared"));
    const std::string json = Read(out / "results.json");
    ASSERT_FALSE(json.empty());
    EXPECT_EQ(json.back(), '\n');
    YAML::Node results;
    ASSERT_NO_THROW(results = YAML::Load(json));
    EXPECT_TRUE(results["T_cam_imu"]) << json.substr(0, 200);
    for (const char* f : {"camchain-imucam.yaml", "imu.yaml"}) {
      ASSERT_TRUE(fs::exists(out / f)) << f;
      EXPECT_NO_THROW(YAML::LoadFile((out / f).string())) << f;
    }
    EXPECT_FALSE(Read(out / "summary.txt").empty());
    // plots.json is written before results.json; report.html, drawn from both, after it: where it
    // is, it is whole.
    ASSERT_TRUE(fs::exists(out / "plots.json"));
    EXPECT_NO_THROW(YAML::LoadFile((out / "plots.json").string()));
    if (fs::exists(out / "report.html")) {
      const std::string html = Read(out / "report.html");
      EXPECT_EQ(html.substr(html.size() - std::min<size_t>(html.size(), 8)), "</html>\n");
    }
  }
  std::printf("calibration %.2f s; 20 runs killed (10 at random, 10 the moment results.json appeared): %d ran to their "
              "end, %d folders with results.json (all complete), %d temporary files left by killed writes\n",
              whole_s, completed, with_results, temporaries);
  EXPECT_LT(completed, 20) << "no run was killed: the test tested nothing";
}

}  // namespace
}  // namespace vical

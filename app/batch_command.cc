// `vical batch --manifest M --out O [--shard i/N] [--jobs K]`: every dataset of the manifest (or of
// one shard of it) run by its own `vical` process (calibrate, compare or discover), K at a time.
// Each writes into a hidden folder O/.partial-<name>-<pid>/ that is renamed to O/<name>/ when the
// run ends, so a preempted shard leaves no half-written results, only partial folders that the
// rerun replaces. A dataset that fails is recorded (O/<name>/status.json with its error and exit
// code, its log in O/<name>/run.log) and the batch goes on. O/batch.json (a shard:
// O/batch-shard-i-of-N.json) lists every dataset of the run with its status. `vical merge O` (and
// an unsharded batch at its end) writes the fleet table (core/pipeline/fleet.h).
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "app/batch_command.h"
#include "app/commands.h"
#include "core/simulation/study.h"
#include "core/io/json_writer.h"
#include "core/pipeline/batch.h"
#include "core/pipeline/fleet.h"
#include "core/pipeline/report_html.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/process.h"

namespace vical {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Outcome {
  std::string status;  // "ok" | "failed" | "stopped"
  std::string error;
  int exit_code = 0;
  double wall_s = 0;
};

// The error the run printed last ("vical calibrate: error: ..."), else its last line.
std::string ErrorIn(const fs::path& log) {
  std::ifstream in(log);
  std::string line, error, last;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    last = line;
    if (const size_t at = line.find("error: "); at != std::string::npos) error = line.substr(at + 7);
  }
  return error.empty() ? last : error;
}

void WriteStatus(const BatchDataset& d, const Outcome& o, const fs::path& path) {
  JsonWriter w;
  w.BeginObject().Key("name").Value(d.name).Key("path").Value(d.path).Key("status").Value(o.status);
  w.Key("error").Value(o.error).Key("exit_code").Value(o.exit_code).Key("wall_s").Value(o.wall_s).EndObject();
  w.WriteFile(path.string());
}

int BatchCommand(const Args& a, PluginRegistry&) {
  const BatchManifest m = LoadBatchManifest(a.Get("--manifest"));
  const BatchShard shard = BatchShard::Parse(a.Get("--shard", "0/1"));
  const int jobs = a.GetInt("--jobs", 1);
  if (jobs < 1 || jobs > 256) VICAL_THROW("--jobs " << jobs << ": expected 1 to 256");
  const fs::path out(a.Get("--out"));
  fs::create_directories(out);
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  std::vector<size_t> mine;
  for (size_t k = 0; k < m.datasets.size(); ++k)
    if (shard.Contains(k)) mine.push_back(k);
  const bool quiet = a.Has("--quiet");
  if (!quiet)
    std::printf("vical batch: %zu of %zu datasets (%s), %s each, %d at a time\n", mine.size(), m.datasets.size(),
                shard.count == 1 ? "all" : ("shard " + std::to_string(shard.index) + "/" + std::to_string(shard.count)).c_str(),
                m.run.c_str(), jobs);

  // A preempted earlier run of these datasets left its partial folders: they go first.
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(out, ec)) {
    const std::string f = entry.path().filename().string();
    for (size_t k : mine)
      if (f.rfind(".partial-" + m.datasets[k].name + "-", 0) == 0) fs::remove_all(entry.path(), ec);
  }
  struct Running {
    size_t k;
    fs::path partial;
    Clock::time_point start;
  };
  std::map<pid_t, Running> running;
  std::map<size_t, Outcome> outcomes;
  size_t next = 0;
  auto finish = [&](const Running& r, int status) {
    const BatchDataset& d = m.datasets[r.k];
    Outcome o;
    o.exit_code = ExitStatus(status);
    o.wall_s = std::chrono::duration<double>(Clock::now() - r.start).count();
    o.status = o.exit_code == 0 ? "ok" : o.exit_code == kExitStopped ? "stopped" : "failed";
    if (o.exit_code == kExitCalibrationFailed) o.error = "the calibration failed its checks (results.json: \"valid\": false)";
    else if (o.exit_code != 0) o.error = ErrorIn(r.partial / "run.log");
    if (o.exit_code == 127 && o.error.empty()) o.error = "cannot run " + self;
    WriteStatus(d, o, r.partial / "status.json");
    // The finished folder replaces an earlier run's in one rename.
    const fs::path final_dir = out / d.name;
    std::error_code ec;
    if (fs::exists(final_dir)) {
      const fs::path old = out / (".old-" + d.name + "-" + std::to_string(::getpid()));
      fs::rename(final_dir, old, ec);
      fs::remove_all(old, ec);
    }
    fs::rename(r.partial, final_dir);
    // report.html names its folder: drawn again where it now is.
    if (fs::exists(final_dir / "report.html")) {
      try {
        WriteHtmlReport(final_dir.string());
      } catch (const Error& e) {
        o.error += (o.error.empty() ? "" : "; ") + std::string("report.html not redrawn: ") + e.what();
        WriteStatus(d, o, final_dir / "status.json");  // with that said too
      }
    }
    outcomes[r.k] = o;
    if (!quiet)
      std::printf("  %-24s %-7s %6.1f s%s%s\n", d.name.c_str(), o.status.c_str(), o.wall_s, o.error.empty() ? "" : "  ",
                  o.error.c_str());
    std::fflush(stdout);
  };
  while (next < mine.size() || !running.empty()) {
    while (next < mine.size() && static_cast<int>(running.size()) < jobs && !StopRequested()) {
      const size_t k = mine[next++];
      const BatchDataset& d = m.datasets[k];
      const fs::path partial = out / (".partial-" + d.name + "-" + std::to_string(::getpid()));
      std::error_code ec;
      fs::remove_all(partial, ec);
      fs::create_directories(partial);
      std::vector<std::string> argv = {self, m.run, "--data", d.path, "--out", partial.string(), "--quiet"};
      if (!d.profile.empty()) argv.insert(argv.end(), {"--profile", d.profile});
      running[StartProgram(argv, (partial / "run.log").string())] = {k, partial, Clock::now()};
    }
    if (running.empty()) break;  // stopped before the rest started
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      VICAL_THROW("vical batch: waitpid failed");
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    finish(it->second, status);
    running.erase(it);
  }

  // The run's table, written at once.
  JsonWriter w;
  w.BeginObject().Key("manifest").Value(m.path).Key("run").Value(m.run);
  w.Key("shard").BeginObject().Key("index").Value(shard.index).Key("count").Value(shard.count).EndObject();
  w.Key("datasets").BeginArray();
  int failed = 0, done = 0;
  for (size_t k : mine) {
    const BatchDataset& d = m.datasets[k];
    w.BeginObject().Key("name").Value(d.name).Key("path").Value(d.path);
    const auto it = outcomes.find(k);
    if (it == outcomes.end()) {
      w.Key("status").Value("not run").EndObject();
      continue;
    }
    ++done;
    failed += it->second.status == "ok" ? 0 : 1;
    w.Key("status").Value(it->second.status).Key("error").Value(it->second.error);
    w.Key("exit_code").Value(it->second.exit_code).Key("wall_s").Value(it->second.wall_s).EndObject();
  }
  w.EndArray().EndObject();
  const std::string label = shard.Label();
  w.WriteFile((out / (label.empty() ? "batch.json" : "batch-" + label + ".json")).string());
  if (!quiet)
    std::printf("vical batch: %d of %zu datasets ran, %d failed; results in %s\n", done, mine.size(), failed,
                fs::absolute(out).lexically_normal().string().c_str());
  if (StopRequested()) return kExitStopped;
  // The whole batch ran here: its fleet table too (shards are merged by `vical merge` once all ran).
  if (shard.count == 1) {
    const FleetSummary f = MergeFleet(out.string());
    if (!quiet) std::printf("%s", f.text.c_str());
  }
  return failed > 0 ? kExitBatchFailures : 0;
}

int MergeCommand(const Args& a, PluginRegistry&) {
  const std::string dir = a.positional.at(0);
  if (HasStudyShards(dir)) {  // the shards of `vical study --shard`
    const StudyResult r = MergeStudyShards(dir);
    std::printf("%s", FormatStudyTable(r).c_str());
    WriteStudyOutputs(r, dir);
    return r.failures == 0 ? 0 : 1;
  }
  const FleetSummary f = MergeFleet(dir);
  std::printf("%s\nfleet table written to %s (fleet.json, fleet.csv)\n", f.text.c_str(),
              fs::absolute(dir).lexically_normal().string().c_str());
  return 0;
}

}  // namespace

void RegisterBatchCommand(PluginRegistry* r) {
  r->AddCommand({"batch",
                 "many recordings from a manifest, each in its own process: calibrate, compare or discover; "
                 "sharded for cluster job arrays",
                 {{"--manifest", "FILE", "the batch manifest (YAML: schema_version, run, profile, datasets)", true},
                  {"--out", "DIR", "output folder: <name>/ per dataset, batch.json", true},
                  {"--shard", "I/N", "run only the I-th of N disjoint parts (dataset k belongs to part k mod N)"},
                  {"--jobs", "K", "datasets run at once (default 1)"},
                  {"--quiet", "", "no table"}},
                 "vical batch --manifest fleet.yaml --out out/fleet --shard $SLURM_ARRAY_TASK_ID/4",
                 false,
                 BatchCommand});
  r->AddCommand({"merge",
                 "the fleet table of a batch's output folder (per rig its parameters and flags, the fleet's spread, "
                 "the causes most rigs share), or the table of a sharded study, once every shard ran",
                 {{"DIR", "", "the --out folder of vical batch or of vical study --shard", true}},
                 "vical merge out/fleet",
                 false,
                 MergeCommand});
}

}  // namespace vical

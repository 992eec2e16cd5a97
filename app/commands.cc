#include "app/commands.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/diagnostics/coverage.h"
#include "core/diagnostics/residual_report.h"
#include "core/io/json_writer.h"
#include "core/pipeline/camera_calibration.h"
#include "core/pipeline/batch.h"
#include "core/pipeline/compare.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/detection_run.h"
#include "core/pipeline/discovery.h"
#include "core/pipeline/discovery_report.h"
#include "core/pipeline/plots_json.h"
#include "core/pipeline/plugin_abi.h"
#include "core/pipeline/report_html.h"
#include "core/simulation/study.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/process.h"
#include "app/batch_command.h"
#include "app/version.h"
#include "core/cli/args.h"
#include "plugins/all_plugins.h"  // the plugins layer's one entry point; no plugin's own header

namespace vical {
namespace {

int CalibrateCommand(const Args& a, PluginRegistry& registry) {
  const Profile profile = ProfileForRun(a, &registry);
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  cb.progress({"load", 0.0, profile.data.path});
  const Dataset dataset = LoadDataset(profile, registry, cb, LoadOptionsFor(a));
  cb.progress({"load", 1.0, ""});
  CalibrationReport report;
  try {
    report = CalibrateDataset(dataset, profile, registry, cb, /*with_plots=*/true);
  } catch (const Stopped&) {
    throw;  // stopped on request: nothing is written
  } catch (const Error& e) {
    // The data loaded but cannot be calibrated: say so in results.json too, so that a script
    // reading it never takes an older result in that folder for this run's.
    WriteFailedResultsJson(dataset.source, e.what(), a.Get("--out"));
    throw;
  }
  WriteCalibrationOutputs(report, a.Get("--out"));
  std::printf("%s", FormatSummary(report).c_str());
  const std::string out = std::filesystem::absolute(a.Get("--out")).lexically_normal().string();
  if (!report.valid) {
    std::printf("\ncalibration failed: %s\nresults written to %s for inspection (results.json with \"valid\": false, "
                "failed-camchain-imucam.yaml, failed-imu.yaml, summary.txt)\n",
                report.invalid_reasons.front().c_str(), out.c_str());
    return kExitCalibrationFailed;
  }
  std::printf("\nresults written to %s (results.json, camchain-imucam.yaml, imu.yaml, summary.txt, report.html)\n",
              out.c_str());
  return 0;
}

// The registry as the command line set it up (RunCommandLine loads --plugin-path).
int PluginsCommand(const Args&, PluginRegistry& registry) {
  for (const auto& info : registry.List())
    std::printf("%-16s %-20s %s%s\n", PluginKindName(info.kind), info.name.c_str(), info.description.c_str(),
                info.origin == "built-in" ? "" : ("  [" + info.origin + "]").c_str());
  return 0;
}

int ProfileCommand(const Args& a, PluginRegistry& registry) {
  if (a.positional.size() != 2 || a.positional[0] != "check") VICAL_THROW("usage: vical profile check FILE");
  const std::string file = a.positional[1];
  const Profile p = CheckProfile(file, &registry);
  std::printf("# %s is valid; effective values:\n%s", file.c_str(), ProfileToYaml(p).c_str());
  return 0;
}

int SimulateCommand(const Args& a, PluginRegistry& registry) {
  Scenario sc = LoadScenario(a.Get("--scenario"));
  if (a.Has("--duration")) {
    sc.duration_s = a.GetDouble("--duration", 0);
    if (!(sc.duration_s > 0)) VICAL_THROW("--duration must be positive, got " << a.Get("--duration"));
  }
  SimulationTruth truth;
  const int trial = a.GetInt("--trial", 0);
  const Dataset d = Simulate(sc, registry, trial, &truth);
  WriteSimulation(sc, d, truth, a.Get("--out"), &registry);
  std::printf("simulated %.1f s: %d IMU samples, %d frames (%d with the target, %d corners), "
              "mean angular rate %.1f deg/s, mean acceleration %.2f m/s^2\n",
              sc.duration_s, truth.imu_samples, truth.frames, truth.frames_with_target, truth.corners,
              truth.mean_angular_rate_deg_s, truth.mean_acceleration_m_s2);
  std::printf("dataset written to %s (truth.json beside the data)\n",
              std::filesystem::absolute(a.Get("--out")).lexically_normal().string().c_str());
  return 0;
}

// "a,b,c" -> {a, b, c}; every name must be a registered IMU model (checked before any work).
std::vector<std::string> ParseModelList(const std::string& list, const PluginRegistry& registry) {
  std::vector<std::string> models;
  for (const std::string& m : SplitList(list)) {
    registry.CreateImuModel(m);
    models.push_back(m);
  }
  if (models.empty()) VICAL_THROW("--models lists no model");
  return models;
}

}  // namespace

// study.json, study.txt, plots.json and report.html of a study (also of merged shards).
void WriteStudyOutputs(const StudyResult& r, const std::string& dir) {
  std::filesystem::create_directories(dir);
  const std::string path = (std::filesystem::path(dir) / "study.json").string();
  WriteStudyJson(r, path);
  WriteFileAtomically((std::filesystem::path(dir) / "study.txt").string(), FormatStudyTable(r));
  WritePlotsJson(StudyPlots(r, "Normalised errors"), (std::filesystem::path(dir) / "plots.json").string());
  WriteHtmlReport(dir);
  std::printf("study written to %s (study.json, study.txt, report.html)\n", path.c_str());
}

namespace {

int StudyCommand(const Args& a, PluginRegistry& registry) {
  const Scenario sc = LoadScenario(a.Get("--scenario"));
  const int trials = a.GetInt("--trials", 10);
  if (trials < 1) VICAL_THROW("--trials must be at least 1");
  Profile profile;
  if (a.Has("--profile")) profile = LoadProfile(a.Get("--profile"));
  for (const auto& dir : profile.plugin_path) LoadPluginPath(dir, &registry);
  ProgressPrinter printer;
  if (a.Has("--discover")) {
    // Model discovery on every trial: false discoveries (null scenario) or detection rates.
    DiscoveryOptions options = profile.discovery;
    options.alpha = a.GetDouble("--alpha", options.alpha);
    const std::vector<std::string> expected = SplitList(a.Get("--expect", ""));
    std::vector<double> scales;
    for (const auto& x : SplitList(a.Get("--scales", "1"))) scales.push_back(ParseDouble(x, "--scales"));
    int done = 0;
    const DiscoveryStudy st = RunDiscoveryStudy(sc, profile, registry, options, expected, scales, trials,
                                                [&](const DiscoveryTrial& t) {
                                                  ++done;
                                                  std::string causes;
                                                  for (const auto& c : t.causes) causes += " " + c;
                                                  printer({"study", static_cast<double>(done) / (trials * scales.size()),
                                                           "scale " + std::to_string(t.scale) + " trial " +
                                                               std::to_string(t.trial) +
                                                               (t.ok ? " causes:" + (causes.empty() ? " none" : causes)
                                                                     : " FAILED: " + t.error)});
                                                });
    const std::string table = FormatDiscoveryStudy(st);
    std::printf("%s", table.c_str());
    if (a.Has("--out")) {
      const std::filesystem::path out(a.Get("--out"));
      std::filesystem::create_directories(out);
      WriteDiscoveryStudyJson(st, (out / "discovery-study.json").string());
      WriteFileAtomically((out / "discovery-study.txt").string(), table);
      WriteHtmlReport(out.string());
    }
    return 0;
  }
  if (a.Has("--models")) {
    // The same trials with each model: the Table IV repeatability comparison.
    const std::vector<std::string> models = ParseModelList(a.Get("--models"), registry);
    int done = 0;
    const auto studies = RunModelStudy(sc, profile, models, registry, trials,
                                       [&](const std::string& m, const TrialResult& t) {
                                         ++done;
                                         printer({"study", static_cast<double>(done) / (trials * models.size()),
                                                  m + " trial " + std::to_string(t.trial) +
                                                      (t.ok ? " ok" : " FAILED: " + t.error)});
                                       });
    int failures = 0;
    for (const auto& st : studies) {
      std::printf("== %s\n%s", st.imu_model.c_str(), FormatStudyTable(st.result).c_str());
      failures += st.result.failures;
    }
    const std::string table = FormatModelStudyTable(studies);
    std::printf("\n%s", table.c_str());
    if (a.Has("--out")) {
      const std::filesystem::path out(a.Get("--out"));
      std::filesystem::create_directories(out);
      for (const auto& st : studies) WriteStudyJson(st.result, (out / ("study-" + st.imu_model + ".json")).string());
      WriteModelStudyJson(studies, (out / "model-study.json").string());
      WriteFileAtomically((out / "model-study.txt").string(), table);
      std::vector<PlotSection> plots;
      for (const auto& st : studies)
        for (PlotSection& p : StudyPlots(st.result, "Model " + st.imu_model + ": normalised errors")) plots.push_back(std::move(p));
      WritePlotsJson(plots, (out / "plots.json").string());
      WriteHtmlReport(out.string());
      std::printf("studies written to %s (model-study.json, model-study.txt, study-<model>.json, report.html)\n",
                  std::filesystem::absolute(out).lexically_normal().string().c_str());
    }
    return failures == 0 ? 0 : 1;
  }
  if (a.Has("--shard")) {
    // One part of the trials (t mod N = i), merged with the others by `vical merge`.
    const BatchShard shard = BatchShard::Parse(a.Get("--shard"));
    if (!a.Has("--out")) VICAL_THROW("--shard needs --out (the folder every shard writes into)");
    std::vector<TrialResult> results;
    for (int t = 0; t < trials; ++t) {
      if (!shard.Contains(static_cast<size_t>(t))) continue;
      results.push_back(RunStudyTrial(sc, profile, registry, t));
      printer({"study", static_cast<double>(t + 1) / trials,
               "trial " + std::to_string(t) + (results.back().ok ? " ok" : " FAILED: " + results.back().error)});
    }
    const std::filesystem::path out(a.Get("--out"));
    std::filesystem::create_directories(out);
    const std::string path = (out / ("study-" + shard.Label() + ".json")).string();
    WriteStudyShardJson(results, trials, shard.index, shard.count, path);
    std::printf("%zu of %d trials written to %s (vical merge %s: the study's table once every shard ran)\n",
                results.size(), trials, path.c_str(), out.string().c_str());
    int failures = 0;
    for (const auto& t : results) failures += t.ok ? 0 : 1;
    return failures == 0 ? 0 : 1;
  }
  const StudyResult r = RunStudy(sc, profile, registry, trials, [&](const TrialResult& t) {
    printer({"study", static_cast<double>(t.trial + 1) / trials,
             "trial " + std::to_string(t.trial) + (t.ok ? " ok" : " FAILED: " + t.error)});
  });
  std::printf("%s", FormatStudyTable(r).c_str());
  if (a.Has("--out")) WriteStudyOutputs(r, a.Get("--out"));
  return r.failures == 0 ? 0 : 1;
}

int DiscoverCommand(const Args& a, PluginRegistry& registry) {
  const Profile profile = ProfileForRun(a, &registry);
  DiscoveryOptions options = profile.discovery;
  options.alpha = a.GetDouble("--alpha", options.alpha);
  if (a.Has("--candidates")) options.candidates = SplitList(a.Get("--candidates"));
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  const Dataset dataset = LoadDataset(profile, registry, cb, LoadOptionsFor(a));
  const DiscoveryResult r = Discover(dataset, profile, registry, options, cb);
  const std::filesystem::path out(a.Get("--out"));
  WriteDiscoveryOutputs(r, out.string());
  const std::string summary = FormatDiscoverySummary(r);
  std::printf("%s\ndiscovery written to %s (discovery.json, discovery.txt, report.html, final/ with the final model's\n"
              "results, plots/ with residual plots of the starting and the final model)\n",
              summary.c_str(), std::filesystem::absolute(out).lexically_normal().string().c_str());
  return 0;
}

int CompareCommand(const Args& a, PluginRegistry& registry) {
  const Profile profile = ProfileForRun(a, &registry);
  const std::vector<std::string> models = ParseModelList(a.Get("--models", "basic,intrinsic,size-effect"), registry);
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  const Dataset dataset = LoadDataset(profile, registry, cb, LoadOptionsFor(a));
  const ModelComparison c = CompareModels(dataset, profile, models, registry, cb, /*with_plots=*/true);
  const std::filesystem::path out(a.Get("--out"));
  WriteComparisonOutputs(c, out.string());
  const std::string table = FormatComparisonTable(c);
  std::printf("%s\ncomparison written to %s (comparison.json, comparison.txt, report.html, one results folder per model)\n",
              table.c_str(), std::filesystem::absolute(out).lexically_normal().string().c_str());
  return 0;
}

// The registered detection outputs' options (--overlays N, --video, ...) came with the command's.
int DetectCommand(const Args& a, PluginRegistry& registry) {
  const Profile profile = ProfileForRun(a, &registry);
  const std::filesystem::path out(a.Get("--out"));
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  const DetectionRunResult r = RunDetection(profile, registry, cb, out.string(), a.options);
  std::printf("%s\ndetection written to %s (detections/<camera>/corners.csv, coverage.json, coverage.txt, report.html%s)\n",
              r.summary.c_str(), std::filesystem::absolute(out).lexically_normal().string().c_str(), r.outputs.c_str());
  return 0;
}

// `vical calibrate-cameras`: intrinsics of every camera and their transforms, without an IMU.
int CalibrateCamerasCommand(const Args& a, PluginRegistry& registry) {
  const Profile profile = ProfileForRun(a, &registry);
  const std::filesystem::path out(a.Get("--out"));
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  LoadOptions load = LoadOptionsFor(a);
  load.cameras_only = true;
  cb.progress({"load", 0.0, profile.data.path});
  Dataset dataset = LoadDataset(profile, registry, cb, load);
  cb.progress({"load", 1.0, ""});
  CameraCalibrationOptions options = profile.camera_calibration;
  options.solver = profile.solver;
  const CameraCalibrationResult result = CalibrateCameras(dataset, options, cb.progress, cb.warn);
  const std::string summary = WriteCameraCalibration(result, dataset, out.string());
  // The coverage of the target over each image, with the calibrated cameras' PnP poses.
  for (size_t c = 0; c < dataset.cameras.size(); ++c) dataset.cameras[c].model = result.cameras[c].model;
  std::string text;
  WriteCoverageOutputs(dataset, out.string(), &text);
  WriteHtmlReport(out.string());
  std::printf("%s\n%s\nresults written to %s (camchain.yaml, cameras.json, summary.txt, rejected-corners.csv, "
              "coverage.json, report.html)\n",
              summary.c_str(), text.c_str(), std::filesystem::absolute(out).lexically_normal().string().c_str());
  return 0;
}

// The first of `names` that is an executable on PATH ("" if none).
std::string FindOnPath(const std::vector<std::string>& names) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  std::vector<std::string> folders;
  for (std::string d; std::getline(dirs, d, ':');) folders.push_back(d.empty() ? "." : d);
  for (const std::string& n : names)
    for (const std::string& d : folders) {
      const std::filesystem::path candidate = std::filesystem::path(d) / n;
      if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    }
  return "";
}

// `vical report DIR`: report.html again from the folder's JSON files; with --pdf also report.pdf,
// printed by a headless Chromium.
int ReportCommand(const Args& a, PluginRegistry&) {
  const std::string dir = a.positional.at(0);
  HtmlReportOptions options;
  options.generator = std::string("vical ") + kVicalVersion + " (commit " + kVicalCommit + ")";
  const std::string html = WriteHtmlReport(dir, options);
  const std::string abs = std::filesystem::absolute(html).lexically_normal().string();
  std::printf("report written to %s\n", abs.c_str());
  if (!a.Has("--pdf")) return 0;
  const std::string chromium = FindOnPath({"chromium", "chromium-browser", "google-chrome"});
  if (chromium.empty())
    VICAL_THROW("--pdf needs a headless Chromium (chromium on PATH; on Debian: apt-get install chromium, or "
                "scripts/install-deps.sh report); report.html is written");
  const std::string pdf = (std::filesystem::path(abs).parent_path() / "report.pdf").string();
  const std::string tmp = pdf + ".tmp.pdf";
  // --no-sandbox: Chromium refuses to run as root with its sandbox, and the page is our own file.
  // Chromium's own messages (D-Bus absent on a server, ...) go to a file, shown only if it fails.
  const std::string log = pdf + ".chromium.log";
  const int status = RunProgram({chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-pdf-header-footer",
                                 "--print-to-pdf=" + tmp, "file://" + abs},
                                log);
  std::error_code ec;
  if (status != 0 || !std::filesystem::exists(tmp) || std::filesystem::file_size(tmp, ec) == 0) {
    std::filesystem::remove(tmp, ec);
    std::ifstream in(log);
    std::string text((std::istreambuf_iterator<char>(in)), {});
    if (text.size() > 2000) text = "..." + text.substr(text.size() - 2000);
    VICAL_THROW(chromium << " could not print " << abs << " (exit status " << status << "); report.html is written. "
                         << "Chromium said:\n" << text);
  }
  std::filesystem::remove(log, ec);
  std::filesystem::rename(tmp, pdf);
  std::printf("PDF written to %s\n", pdf.c_str());
  return 0;
}

// `vical completion bash`: the completion script. It asks the binary itself (`vical __complete`),
// so plugins' commands and options complete like the built-ins.
int CompletionCommand(const Args& a, PluginRegistry&) {
  if (a.positional.at(0) != "bash") VICAL_THROW("completion: only bash is supported, got '" << a.positional[0] << "'");
  std::error_code ec;
  const std::string self = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  std::printf(
      "# bash completion for vical: eval \"$(vical completion bash)\" (or save it in\n"
      "# /etc/bash_completion.d/vical)\n"
      "_vical() {\n"
      "  local cur=\"${COMP_WORDS[COMP_CWORD]}\" words\n"
      "  words=$(\"${COMP_WORDS[0]}\" __complete \"$COMP_CWORD\" \"${COMP_WORDS[@]:1:COMP_CWORD-1}\" 2>/dev/null)\n"
      "  if [ \"$words\" = \"<files>\" ]; then\n"
      "    COMPREPLY=($(compgen -f -- \"$cur\"))\n"
      "  else\n"
      "    COMPREPLY=($(compgen -W \"$words\" -- \"$cur\"))\n"
      "  fi\n"
      "}\n"
      "complete -o filenames -F _vical vical%s%s\n",
      self.empty() ? "" : " ", self.c_str());
  return 0;
}

}  // namespace

void RegisterAppCommands(PluginRegistry* r) {
  const CommandOption data{"--data", "DIR|BAG", "the recording: an ASL or Kalibr folder, a .bag or an .lcmlog "
                                                "(default: the profile's data.path)"};
  const CommandOption source{"--source", "NAME", "data source plugin (default: from what --data is)"};
  const CommandOption profile{"--profile", "FILE", "profile YAML; its defaults where a key is absent"};
  const CommandOption quiet{"--quiet", "", "no progress bars"};
  const CommandOption redetect{"--redetect", "", "detect the target again instead of reading cached detections"};
  const CommandOption cameras{"--cameras", "cam0,cam1|all",
                              "a rig: these cameras calibrated jointly, the first the reference (default: the "
                              "profile's data.cameras, or data.camera alone)"};
  auto out = [](const std::string& what) { return CommandOption{"--out", "DIR", "output folder: " + what, true}; };
  r->AddCommand({"calibrate", "camera-IMU calibration: T_cam_imu, time offset, IMU intrinsics with sigmas (Kalibr's YAML out)",
                 {data, out("results.json, camchain-imucam.yaml, imu.yaml, summary.txt"), profile, cameras, source, redetect,
                  quiet},
                 "vical calibrate --data ../shared/data/euroc-imu-april --out out/euroc --profile profiles/euroc.yaml",
                 false,
                 CalibrateCommand});
  r->AddCommand({"calibrate-cameras",
                 "camera calibration without an IMU: intrinsics, distortion and camera-to-camera transforms with "
                 "sigmas (Kalibr's camchain.yaml out)",
                 {data, out("camchain.yaml, cameras.json, summary.txt, rejected-corners.csv, coverage.json, report.html"),
                  profile, source, redetect, quiet},
                 "vical calibrate-cameras --data ../shared/data/euroc-cam-april --out out/cameras",
                 false,
                 CalibrateCamerasCommand});
  r->AddCommand({"simulate", "a simulated recording of a scenario with its truth (truth.json)",
                 {{"--scenario", "FILE", "scenario YAML (profiles/scenarios/)", true},
                  out("the dataset in the ASL layout with truth.json"),
                  {"--trial", "N", "trial number: seeds the noise and picks the time offset (default 0)"},
                  {"--duration", "S", "length in seconds (default: the scenario's)"}},
                 "vical simulate --scenario profiles/scenarios/paper-2013.yaml --out out/sim --trial 1",
                 false,
                 SimulateCommand});
  r->AddCommand({"study", "Monte Carlo study: errors against sigmas, models side by side, or discovery's detection rates",
                 {{"--scenario", "FILE", "scenario YAML", true},
                  {"--trials", "N", "trials per model or scale (default 10)"},
                  {"--out", "DIR", "where the tables go (study.json, model-study.json, discovery-study.json)"},
                  profile,
                  {"--models", "a,b,c", "compare these IMU models on the same trials"},
                  {"--discover", "", "run discovery on every trial: its detection or false-discovery rate"},
                  {"--shard", "I/N", "run only the trials t with t mod N = I into --out (vical merge makes the table)"},
                  {"--expect", "effect,...", "with --discover: the effects the scenario hides"},
                  {"--scales", "1,0.5,...", "with --discover: the hidden effects' magnitudes, relative to the scenario's"},
                  {"--alpha", "A", "with --discover: significance level (default: the profile's discovery.alpha)"}},
                 "vical study --scenario profiles/scenarios/effects/time-drift.yaml --trials 20 --discover "
                 "--expect time-drift --profile profiles/discover/sim.yaml",
                 false,
                 StudyCommand});
  r->AddCommand({"compare", "the same data calibrated with each IMU model: cost, AIC, BIC, sigmas",
                 {data, out("comparison.json, comparison.txt, a results folder per model"),
                  {"--models", "a,b,c", "IMU models to compare (default basic,intrinsic,size-effect)"}, profile, cameras,
                  source, redetect, quiet},
                 "vical compare --data ../shared/data/euroc-imu-april --out out/compare",
                 false,
                 CompareCommand});
  r->AddCommand({"discover", "model discovery: finds the effects the data show, extends the model, measures the gain",
                 {data, out("discovery.json, discovery.txt, final/, plots/"), profile,
                  {"--alpha", "A", "significance level of the score tests (default: the profile's discovery.alpha)"},
                  {"--candidates", "a,b", "test only these effects (default: every effect the plugins offer)"}, cameras,
                  source, redetect, quiet},
                 "vical discover --data ../shared/data/euroc-imu-april --out out/discover",
                 false,
                 DiscoverCommand});
  r->AddCommand({"detect", "target detection with its coverage report, cached for later runs",
                 {data, out("detections/<camera>/corners.csv, coverage.json, coverage.txt"), profile, source, quiet},
                 "vical detect --data ../shared/data/euroc-imu-april --out out/detect --overlays 10",
                 /*detection_outputs=*/true,
                 DetectCommand});
  RegisterBatchCommand(r);
  r->AddCommand({"report", "report.html of an output folder again from its JSON files (calibrate, compare, discover, detect, ingest)",
                 {{"DIR", "", "the output folder of a run", true},
                  {"--pdf", "", "also report.pdf, printed by a headless Chromium (chromium on PATH)"}},
                 "vical report out/euroc --pdf",
                 false,
                 ReportCommand});
  r->AddCommand({"plugins", "the registered plugins and commands", {}, "vical plugins --plugin-path build/examples/plugin/example_plugin_dir",
                 false, PluginsCommand});
  r->AddCommand({"profile", "validates a profile and prints its effective values",
                 {{"check", "", "the action (check: the only one)", true}, {"FILE", "", "the profile YAML", true}},
                 "vical profile check profiles/euroc.yaml",
                 false,
                 ProfileCommand});
  r->AddCommand({"completion", "prints the shell completion script (bash)",
                 {{"SHELL", "", "bash", true}},
                 "vical completion bash > ~/.local/share/bash-completion/completions/vical",
                 false,
                 CompletionCommand});
}

void SetUpRegistry(PluginRegistry* registry, const std::vector<std::string>& plugin_path) {
  RegisterAppCommands(registry);  // first: `vical --help` lists the built-in commands first
  RegisterAllPlugins(registry);
  if (const char* env = std::getenv("VICAL_PLUGIN_PATH")) LoadPluginPath(env, registry);
  for (const auto& dir : plugin_path) LoadPluginPath(dir, registry);
}

std::string Usage(const PluginRegistry& registry) {
  std::ostringstream os;
  os << "usage: vical <command> [options]    vical <command> --help: its options and an example\n"
        "       vical --version\ncommands:\n";
  const std::string indent(13, ' ');
  for (const Command& c : registry.Commands()) {
    const std::string name = c.name.size() < 10 ? c.name + std::string(10 - c.name.size(), ' ') : c.name;
    os << "  " << name << " " << UsageLine(OptionsOf(c, registry)) << "\n" << indent << "  " << c.description << "\n";
  }
  os << "every command also takes --plugin-path DIRS (plugins to load besides VICAL_PLUGIN_PATH's) and --help\n";
  return os.str();
}

std::string VersionText() {
  std::ostringstream os;
  os << "vical " << kVicalVersion << " (commit " << kVicalCommit << ")\n"
     << "plugin API " << kPluginApiVersion << "\n"
     << "optional parts: rosbag "
#ifdef VICAL_HAVE_ROSBAG
     << "yes"
#else
     << "no"
#endif
     << ", LCM "
#ifdef VICAL_HAVE_LCM
     << "yes"
#else
     << "no"
#endif
     << ", GUI "
#ifdef VICAL_HAVE_GUI
     << "yes"
#else
     << "no"
#endif
     << "\n";
  return os.str();
}

namespace {

// Every --plugin-path DIRS of a command line: its plugins' commands must be known before dispatch.
std::vector<std::string> PluginPathOptions(const std::vector<std::string>& argv) {
  std::vector<std::string> dirs;
  for (size_t i = 0; i + 1 < argv.size(); ++i)
    if (argv[i] == "--plugin-path") dirs.push_back(argv[i + 1]);
  return dirs;
}

// `vical __complete CWORD WORDS...`: the words that may stand at position CWORD of `vical WORDS...`
// (what the completion script asks), or "<files>" where a file name goes.
std::string Completions(const PluginRegistry& registry, const std::vector<std::string>& argv) {
  if (argv.empty()) return "";
  const int cword = ParseInt(argv[0], "__complete");
  const std::vector<std::string> words(argv.begin() + 1, argv.end());  // after "vical", before the cursor
  std::string out;
  if (cword <= 1) {
    for (const Command& c : registry.Commands()) out += c.name + "\n";
    return out + "--help\n--version\n";
  }
  if (words.empty() || !registry.Has(PluginKind::kCommand, words[0])) return "";
  const std::vector<CommandOption> options = OptionsOf(registry.GetCommand(words[0]), registry);
  if (words.size() >= 2)
    for (const auto& o : options)
      if (o.name == words.back() && !o.value.empty()) return "<files>";  // the option's value
  for (const auto& o : options)
    if (o.name.rfind("--", 0) == 0) out += o.name + "\n";
  return out;
}

}  // namespace

int RunCommandLine(const std::vector<std::string>& argv) {
  PluginRegistry registry;
  SetUpRegistry(&registry, PluginPathOptions(argv));
  if (argv.empty()) {
    std::fputs(Usage(registry).c_str(), stderr);
    return 2;
  }
  const std::string& name = argv[0];
  const std::vector<std::string> rest(argv.begin() + 1, argv.end());
  if (name == "--help" || name == "-h" || name == "help") {
    std::fputs(Usage(registry).c_str(), stdout);
    return 0;
  }
  if (name == "--version") {
    std::fputs(VersionText().c_str(), stdout);
    return 0;
  }
  if (name == "__complete") {
    std::fputs(Completions(registry, rest).c_str(), stdout);
    return 0;
  }
  if (!registry.Has(PluginKind::kCommand, name)) {
    const std::string close = ClosestMatch(name, registry.Names(PluginKind::kCommand));
    std::fprintf(stderr, "vical: unknown command '%s'%s\n%s", name.c_str(),
                 close.empty() ? "" : ("; did you mean '" + close + "'?").c_str(), Usage(registry).c_str());
    return 2;
  }
  const Command& command = registry.GetCommand(name);
  const std::vector<CommandOption> options = OptionsOf(command, registry);
  if (std::find(rest.begin(), rest.end(), "--help") != rest.end() || std::find(rest.begin(), rest.end(), "-h") != rest.end()) {
    std::fputs(CommandHelp(command, options).c_str(), stdout);
    return 0;
  }
  return command.run(ParseCommandLine(name, options, rest), registry);
}

}  // namespace vical

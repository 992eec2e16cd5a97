#include "app/commands.h"

#include <algorithm>
#include <atomic>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "app/progress_printer.h"
#include "core/pipeline/compare.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/plugin_abi.h"
#include "core/pipeline/discovery.h"
#include "core/pipeline/discovery_report.h"
#include "core/diagnostics/residual_report.h"
#include "core/simulation/study.h"
#include "core/util/error.h"
#include "core/diagnostics/coverage.h"
#include "core/io/json_writer.h"
#include "plugins/detectors/image_output.h"
#include "plugins/register_builtins.h"
#ifdef VICAL_HAVE_ROSBAG
#include "plugins/data_sources/rosbag/rosbag_data_source.h"
#endif
#ifdef VICAL_HAVE_LCM
#include "plugins/lcm/register_lcm.h"
#endif

namespace vical {

namespace {
std::atomic<bool> g_stop_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free, "RequestStop must be async-signal-safe");
}  // namespace

void RequestStop() { g_stop_requested.store(true); }
bool StopRequested() { return g_stop_requested.load(); }
void ClearStopRequest() { g_stop_requested.store(false); }

}  // namespace vical

namespace vical {

std::string Args::Get(const std::string& k, const std::string& fallback) const {
  const auto it = options.find(k);
  return it == options.end() ? fallback : it->second;
}

namespace {
// `text` as read whole by `read` (stod or stol, which report the characters they used), else an
// error naming `what` and the text.
template <typename T, typename Read>
T ReadWhole(const std::string& text, const std::string& what, const char* expected, Read read) {
  size_t used = 0;
  T v{};
  try {
    v = read(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size()) VICAL_THROW(what << ": expected " << expected << ", got '" << text << "'");
  return v;
}
}  // namespace

double ParseDouble(const std::string& text, const std::string& what) {
  return ReadWhole<double>(text, what, "a number", [](const std::string& t, size_t* used) { return std::stod(t, used); });
}

int ParseInt(const std::string& text, const std::string& what) {
  const long v =
      ReadWhole<long>(text, what, "a whole number", [](const std::string& t, size_t* used) { return std::stol(t, used); });
  if (v < INT_MIN || v > INT_MAX) VICAL_THROW(what << ": expected a whole number, got '" << text << "'");
  return static_cast<int>(v);
}

double Args::GetDouble(const std::string& k, double fallback) const {
  return Has(k) ? ParseDouble(Get(k), k) : fallback;
}
int Args::GetInt(const std::string& k, int fallback) const { return Has(k) ? ParseInt(Get(k), k) : fallback; }

Args ParseArgs(const std::vector<std::string>& args, const std::vector<std::string>& with_value,
               const std::vector<std::string>& flags, const std::string& command) {
  Args out;
  auto known = [&]() {
    std::string s;
    for (const auto& k : with_value) s += (s.empty() ? "" : ", ") + k;
    for (const auto& k : flags) s += (s.empty() ? "" : ", ") + k;
    return s;
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.rfind("--", 0) != 0) {
      out.positional.push_back(a);
      continue;
    }
    if (std::find(flags.begin(), flags.end(), a) != flags.end()) {
      out.options[a] = "1";
    } else if (std::find(with_value.begin(), with_value.end(), a) != with_value.end()) {
      if (i + 1 >= args.size()) VICAL_THROW("option " << a << " needs a value");
      out.options[a] = args[++i];
    } else {
      VICAL_THROW("unknown option '" << a << "' for '" << command << "' (valid: " << known() << ")");
    }
  }
  return out;
}

namespace {

// The registry with built-ins and the plugins on VICAL_PLUGIN_PATH and the profile's path.
void SetUpRegistry(PluginRegistry* registry, const std::vector<std::string>& extra_path) {
  RegisterBuiltinPlugins(registry);
#ifdef VICAL_HAVE_LCM
  RegisterLcmPlugins(registry);
#endif
  if (const char* env = std::getenv("VICAL_PLUGIN_PATH")) LoadPluginPath(env, registry);
  for (const auto& dir : extra_path) LoadPluginPath(dir, registry);
}

}  // namespace

Profile SetUpRun(const Args& a, PluginRegistry* registry) {
  Profile profile;
  if (a.Has("--profile")) profile = LoadProfile(a.Get("--profile"));
  if (a.Has("--data")) profile.data.path = a.Get("--data");
  if (a.Has("--source")) {
    profile.data.source = a.Get("--source");
  } else if (a.Has("--data")) {
    // Data given on the command line: the source follows from what it is.
    const std::filesystem::path d(profile.data.path);
    if (d.extension() == ".bag") profile.data.source = "rosbag";
    else if (d.extension() == ".lcmlog") profile.data.source = "lcm-log";
    else if (std::filesystem::exists(d / "mav0")) profile.data.source = "asl";
    else if (std::filesystem::exists(d / "imu0.csv")) profile.data.source = "kalibr-folder";
  }
  std::vector<std::string> plugin_path = profile.plugin_path;
  if (a.Has("--plugin-path")) plugin_path.push_back(a.Get("--plugin-path"));
  SetUpRegistry(registry, plugin_path);
  return profile;
}

namespace {

RunCallbacks PrinterCallbacks(ProgressPrinter* printer) {
  RunCallbacks cb;
  cb.stop = [] { return StopRequested(); };
  cb.progress = [printer](const ProgressEvent& e) { (*printer)(e); };
  cb.warn = [printer](const std::string& w) { printer->Warn(w); };
  return cb;
}

// Detections are cached in <--out>/detections (or the profile's data.detection_cache).
LoadOptions LoadOptionsFor(const Args& a) {
  LoadOptions o;
  o.output_dir = a.Get("--out", "");
  o.redetect = a.Has("--redetect");
  return o;
}

}  // namespace

int CmdCalibrate(const std::vector<std::string>& argv) {
  const Args a = ParseArgs(argv, {"--data", "--source", "--out", "--profile", "--plugin-path"}, {"--quiet", "--redetect"},
                           "calibrate");
  if (!a.Has("--out")) VICAL_THROW("calibrate needs --out DIR");
  PluginRegistry registry;
  const Profile profile = SetUpRun(a, &registry);
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  cb.progress({"load", 0.0, profile.data.path});
  const Dataset dataset = LoadDataset(profile, registry, cb, LoadOptionsFor(a));
  cb.progress({"load", 1.0, ""});
  CalibrationReport report;
  try {
    report = CalibrateDataset(dataset, profile, registry, cb);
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
  std::printf("\nresults written to %s (results.json, camchain-imucam.yaml, imu.yaml, summary.txt)\n",
              out.c_str());
  return 0;
}

int CmdPlugins(const std::vector<std::string>& argv) {
  const Args a = ParseArgs(argv, {"--plugin-path"}, {}, "plugins");
  PluginRegistry registry;
  std::vector<std::string> path;
  if (a.Has("--plugin-path")) path.push_back(a.Get("--plugin-path"));
  SetUpRegistry(&registry, path);
  for (const auto& info : registry.List())
    std::printf("%-13s %-20s %s%s\n", PluginKindName(info.kind), info.name.c_str(), info.description.c_str(),
                info.origin == "built-in" ? "" : ("  [" + info.origin + "]").c_str());
  return 0;
}

int CmdProfile(const std::vector<std::string>& argv) {
  if (argv.size() != 2 || argv[0] != "check") VICAL_THROW("usage: vical profile check FILE");
  const Profile p = LoadProfile(argv[1]);
  PluginRegistry registry;
  SetUpRegistry(&registry, p.plugin_path);
  // Names are checked against the registry, so a typo fails here and not after loading data.
  CreateImuModel(p, registry);
  registry.CreateCameraError(p.model.camera_error);
  registry.CreateDataSource(p.data.source);
  std::printf("# %s is valid; effective values:\n%s", argv[1].c_str(), ProfileToYaml(p).c_str());
  return 0;
}

}  // namespace vical

namespace vical {

int CmdSimulate(const std::vector<std::string>& argv) {
  const Args a = ParseArgs(argv, {"--scenario", "--out", "--trial", "--duration"}, {}, "simulate");
  if (!a.Has("--scenario") || !a.Has("--out")) VICAL_THROW("simulate needs --scenario FILE and --out DIR");
  Scenario sc = LoadScenario(a.Get("--scenario"));
  if (a.Has("--duration")) {
    sc.duration_s = a.GetDouble("--duration", 0);
    if (!(sc.duration_s > 0)) VICAL_THROW("--duration must be positive, got " << a.Get("--duration"));
  }
  PluginRegistry registry;
  SetUpRegistry(&registry, {});
  SimulationTruth truth;
  const int trial = a.GetInt("--trial", 0);
  const Dataset d = Simulate(sc, registry, trial, &truth);
  WriteSimulation(sc, d, truth, a.Get("--out"));
  std::printf("simulated %.1f s: %d IMU samples, %d frames (%d with the target, %d corners), "
              "mean angular rate %.1f deg/s, mean acceleration %.2f m/s^2\n",
              sc.duration_s, truth.imu_samples, truth.frames, truth.frames_with_target, truth.corners,
              truth.mean_angular_rate_deg_s, truth.mean_acceleration_m_s2);
  std::printf("dataset written to %s (truth.json beside the data)\n",
              std::filesystem::absolute(a.Get("--out")).lexically_normal().string().c_str());
  return 0;
}

namespace {
// "a,b,,c" -> {a, b, c}.
std::vector<std::string> SplitList(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  std::string e;
  while (std::getline(ss, e, ','))
    if (!e.empty()) out.push_back(e);
  return out;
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

int CmdStudy(const std::vector<std::string>& argv) {
  const Args a = ParseArgs(argv, {"--scenario", "--trials", "--out", "--profile", "--models", "--expect", "--scales", "--alpha"},
                           {"--discover"}, "study");
  if (!a.Has("--scenario")) VICAL_THROW("study needs --scenario FILE");
  const Scenario sc = LoadScenario(a.Get("--scenario"));
  const int trials = a.GetInt("--trials", 10);
  if (trials < 1) VICAL_THROW("--trials must be at least 1");
  Profile profile;
  if (a.Has("--profile")) profile = LoadProfile(a.Get("--profile"));
  PluginRegistry registry;
  SetUpRegistry(&registry, profile.plugin_path);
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
      std::ofstream((out / "discovery-study.txt").string()) << table;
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
      std::ofstream((out / "model-study.txt").string()) << table;
      std::printf("studies written to %s (model-study.json, model-study.txt, study-<model>.json)\n",
                  std::filesystem::absolute(out).lexically_normal().string().c_str());
    }
    return failures == 0 ? 0 : 1;
  }
  const StudyResult r = RunStudy(sc, profile, registry, trials, [&](const TrialResult& t) {
    printer({"study", static_cast<double>(t.trial + 1) / trials,
             "trial " + std::to_string(t.trial) + (t.ok ? " ok" : " FAILED: " + t.error)});
  });
  std::printf("%s", FormatStudyTable(r).c_str());
  if (a.Has("--out")) {
    std::filesystem::create_directories(a.Get("--out"));
    const std::string path = (std::filesystem::path(a.Get("--out")) / "study.json").string();
    WriteStudyJson(r, path);
    std::printf("study written to %s\n", path.c_str());
  }
  return r.failures == 0 ? 0 : 1;
}

int CmdDiscover(const std::vector<std::string>& argv) {
  const Args a = ParseArgs(argv, {"--data", "--source", "--out", "--profile", "--plugin-path", "--alpha", "--candidates"},
                           {"--quiet", "--redetect"}, "discover");
  if (!a.Has("--out")) VICAL_THROW("discover needs --out DIR");
  PluginRegistry registry;
  const Profile profile = SetUpRun(a, &registry);
  DiscoveryOptions options = profile.discovery;
  options.alpha = a.GetDouble("--alpha", options.alpha);
  if (a.Has("--candidates")) options.candidates = SplitList(a.Get("--candidates"));
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  const Dataset dataset = LoadDataset(profile, registry, cb, LoadOptionsFor(a));
  const DiscoveryResult r = Discover(dataset, profile, registry, options, cb);
  const std::filesystem::path out(a.Get("--out"));
  std::filesystem::create_directories(out);
  WriteDiscoveryJson(r, (out / "discovery.json").string());
  const std::string summary = FormatDiscoverySummary(r);
  std::ofstream((out / "discovery.txt").string()) << summary;
  WriteCalibrationOutputs(r.final_report, (out / "final").string());
  std::filesystem::create_directories(out / "plots");
  if (!r.steps.empty()) WriteResidualPlots(r.steps.front().analysis, (out / "plots").string(), "start");
  WriteResidualPlots(r.final_analysis, (out / "plots").string(), "final");
  std::printf("%s\ndiscovery written to %s (discovery.json, discovery.txt, final/ with the final model's results,\n"
              "plots/ with residual plots of the starting and the final model)\n",
              summary.c_str(), std::filesystem::absolute(out).lexically_normal().string().c_str());
  return 0;
}

int CmdCompare(const std::vector<std::string>& argv) {
  const Args a = ParseArgs(argv, {"--data", "--source", "--out", "--profile", "--models", "--plugin-path"},
                           {"--quiet", "--redetect"}, "compare");
  if (!a.Has("--out")) VICAL_THROW("compare needs --out DIR");
  PluginRegistry registry;
  const Profile profile = SetUpRun(a, &registry);
  const std::vector<std::string> models = ParseModelList(a.Get("--models", "basic,intrinsic,size-effect"), registry);
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  const Dataset dataset = LoadDataset(profile, registry, cb, LoadOptionsFor(a));
  const ModelComparison c = CompareModels(dataset, profile, models, registry, cb);
  const std::filesystem::path out(a.Get("--out"));
  std::filesystem::create_directories(out);
  WriteComparisonJson(c, (out / "comparison.json").string());
  const std::string table = FormatComparisonTable(c);
  std::ofstream((out / "comparison.txt").string()) << table;
  for (const auto& row : c.rows) WriteCalibrationOutputs(row.report, (out / row.imu_model).string());
  std::printf("%s\ncomparison written to %s (comparison.json, comparison.txt, one results folder per model)\n",
              table.c_str(), std::filesystem::absolute(out).lexically_normal().string().c_str());
  return 0;
}

int CmdDetect(const std::vector<std::string>& argv) {
  const Args a = ParseArgs(argv, {"--data", "--source", "--out", "--profile", "--plugin-path", "--overlays"},
                           {"--quiet", "--video"}, "detect");
  if (!a.Has("--out")) VICAL_THROW("detect needs --out DIR");
  PluginRegistry registry;
  const Profile profile = SetUpRun(a, &registry);
  const std::filesystem::path out(a.Get("--out"));
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  // Every --overlays'th image of each camera is written with its detection drawn on it.
  const int every = a.GetInt("--overlays", a.Has("--video") ? 1 : 0);
  if (every < 0) VICAL_THROW("--overlays needs a number >= 0 (0: no overlays), got " << every);
  LoadOptions load;
  load.output_dir = out.string();
  load.redetect = true;
  if (every > 0)
    load.on_image = [&](const std::string& camera, size_t index, int64_t t_ns, const ImageView& image,
                        const TargetDetection& detection) {
      if (index % every != 0) return;
      const std::filesystem::path dir = out / "overlays" / camera;
      std::error_code ec;
      std::filesystem::create_directories(dir, ec);
      WriteDetectionOverlay((dir / (std::to_string(t_ns) + ".png")).string(), image, detection);
    };
  const Dataset dataset = LoadDataset(profile, registry, cb, load);
  std::filesystem::create_directories(out);
  JsonWriter w;
  w.BeginObject();
  w.Key("dataset").Value(dataset.source);
  w.Key("target").Value(dataset.target->Describe());
  w.Key("cameras").BeginArray();
  std::string text;
  for (const CameraStream& cam : dataset.cameras) {
    const CameraCoverage coverage = AnalyzeCoverage(cam, *dataset.target);
    WriteCoverageJson(w, coverage);
    text += FormatCoverage(coverage);
    if (cam.detection)
      text += "  " + std::to_string(cam.detection->skipped) + " of " + std::to_string(cam.detection->images) +
              " images unusable; detections cached in " + cam.detection->cache_dir + "\n";
    WriteCoverageHeatMap((out / (cam.name + "_coverage.png")).string(), coverage);
    if (a.Has("--video")) {
      std::vector<std::string> files;
      const std::filesystem::path dir = out / "overlays" / cam.name;
      if (std::filesystem::is_directory(dir))
        for (const auto& e : std::filesystem::directory_iterator(dir))
          if (e.path().extension() == ".png") files.push_back(e.path().string());
      // Overlays are named by their timestamps in ns: in time order.
      std::sort(files.begin(), files.end(), [](const std::string& x, const std::string& y) {
        return std::stoll(std::filesystem::path(x).stem().string()) < std::stoll(std::filesystem::path(y).stem().string());
      });
      const std::string video = (out / "overlays" / (cam.name + ".avi")).string();
      if (!WriteVideo(video, files, 20.0)) printer.Warn(video + ": OpenCV could not write the overlay video here");
    }
  }
  w.EndArray();
  w.EndObject();
  w.WriteFile((out / "coverage.json").string());
  std::ofstream((out / "coverage.txt").string()) << text;
  std::printf("%s\ndetection written to %s (detections/<camera>/corners.csv, coverage.json, coverage.txt,\n"
              "<camera>_coverage.png%s)\n",
              text.c_str(), std::filesystem::absolute(out).lexically_normal().string().c_str(),
              every > 0 ? ", overlays/<camera>/" : "");
  return 0;
}

int CmdConvert(const std::vector<std::string>& argv) {
  const Args a = ParseArgs(argv, {"--data", "--to-bag", "--encoding"}, {"--quiet"}, "convert");
  if (!a.Has("--data") || !a.Has("--to-bag")) VICAL_THROW("convert needs --data ASL_FOLDER --to-bag FILE.bag");
#ifdef VICAL_HAVE_ROSBAG
  RosbagWriteOptions options;
  options.encoding = a.Get("--encoding", options.encoding);
  ProgressPrinter printer(a.Has("--quiet"));
  WriteAslAsRosbag(a.Get("--data"), a.Get("--to-bag"), options, [&](const ProgressEvent& e) { printer(e); });
  std::printf("bag written to %s (/imu0, /camN/image_raw%s)\n", a.Get("--to-bag").c_str(),
              options.encoding == "png" || options.encoding == "jpeg" ? "/compressed" : "");
  return 0;
#else
  VICAL_THROW("this vical was built without the rosbag source (install librosbag-storage-dev and libsensor-msgs-dev)");
#endif
}

}  // namespace vical

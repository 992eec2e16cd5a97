#include "ui/models/run_job.h"

#include <filesystem>

#include "core/cli/command_line.h"
#include "core/pipeline/compare.h"
#include "core/pipeline/detection_run.h"
#include "core/pipeline/discovery.h"
#include "core/pipeline/discovery_report.h"
#include "core/pipeline/report_html.h"
#include "core/pipeline/run_files.h"
#include "core/util/error.h"

namespace vical::ui {

namespace fs = std::filesystem;

std::string RunRequest::CommandLine() const {
  std::string c = "vical ";
  c += kind == Kind::kCalibrate ? "calibrate" : kind == Kind::kCompare ? "compare" : kind == Kind::kDiscover ? "discover" : "detect";
  if (!data.empty()) c += " --data " + data;
  c += " --out " + out;
  if (!profile.empty()) c += " --profile " + profile;
  if (kind == Kind::kCompare) {
    c += " --models ";
    for (size_t i = 0; i < models.size(); ++i) c += (i ? "," : "") + models[i];
  }
  if (kind == Kind::kDetect)
    for (const auto& [option, value] : detect_options) c += " " + option + (value.empty() ? "" : " " + value);
  return c;
}

void ExecuteRun(const RunRequest& request, PluginRegistry* registry, const RunCallbacks& cb, const std::string& out_dir) {
  Args args;
  if (!request.data.empty()) args.options["--data"] = request.data;
  if (!request.profile.empty()) args.options["--profile"] = request.profile;
  const Profile profile = ProfileForRun(args, registry);
  if (request.kind == RunRequest::Kind::kDetect) {
    // A flag's value is "1" as the command line passes it.
    std::map<std::string, std::string> options = request.detect_options;
    for (auto& [option, value] : options)
      if (value.empty()) value = "1";
    RunDetection(profile, *registry, cb, out_dir, options);  // coverage, the detection cache, outputs, report
    return;
  }
  LoadOptions load;
  load.output_dir = out_dir;
  if (cb.progress) cb.progress({"load", 0.0, profile.data.path});
  const Dataset dataset = LoadDataset(profile, *registry, cb, load);
  if (cb.progress) cb.progress({"load", 1.0, ""});
  switch (request.kind) {
    case RunRequest::Kind::kCalibrate: {
      const CalibrationReport report = CalibrateDataset(dataset, profile, *registry, cb, /*with_plots=*/true);
      WriteCalibrationOutputs(report, out_dir);
      WriteHtmlReport(out_dir);
      break;
    }
    case RunRequest::Kind::kCompare: {
      if (request.models.empty()) VICAL_THROW("no model to compare");
      for (const auto& m : request.models) registry->CreateImuModel(m);  // throws listing the known models
      const ModelComparison c = CompareModels(dataset, profile, request.models, *registry, cb, /*with_plots=*/true);
      WriteComparisonOutputs(c, out_dir);
      break;
    }
    case RunRequest::Kind::kDiscover: {
      const DiscoveryResult r = Discover(dataset, profile, *registry, profile.discovery, cb);
      WriteDiscoveryOutputs(r, out_dir);
      break;
    }
    case RunRequest::Kind::kDetect:
      break;  // above: it loads the data itself (detecting again)
  }
}

RunJob::RunJob(PluginRegistry* registry, RunRequest request, QObject* parent)
    : QObject(parent), registry_(registry), request_(std::move(request)) {
  qRegisterMetaType<std::shared_ptr<const LiveDiscoveryStep>>();
}

RunJob::~RunJob() {
  Cancel();
  Wait();
}

void RunJob::Start() {
  if (running_) VICAL_THROW("a run is already going");
  if (request_.out.empty()) VICAL_THROW("no output folder given");
  if (fs::exists(request_.out)) VICAL_THROW(request_.out << ": exists already; choose a new output folder");
  Wait();
  cancel_ = false;
  running_ = true;
  thread_ = std::thread([this] { Work(); });
}

void RunJob::Cancel() { cancel_ = true; }

void RunJob::Wait() {
  if (thread_.joinable()) thread_.join();
}

void RunJob::Work() {
  const std::string partial = request_.out + ".incomplete";
  RunCallbacks cb;
  cb.stop = [this] { return cancel_.load(); };
  cb.progress = [this](const ProgressEvent& e) {
    emit Progress(QString::fromStdString(e.stage), e.fraction, QString::fromStdString(e.message));
  };
  cb.warn = [this](const std::string& w) { emit Warning(QString::fromStdString(w)); };
  int steps = 0;
  cb.discovery_step = [this, &steps](const DiscoveryStep& s) {
    auto live = std::make_shared<LiveDiscoveryStep>();
    live->step = ReadDiscoveryStepJson(DiscoveryStepJson(s), "discovery step " + std::to_string(steps + 1));
    live->plots = {DiscoveryStepPlots(s, steps)};
    emit DiscoveryStepDone(++steps, QString::fromStdString(s.accepted), QString::fromStdString(s.decision));
    emit DiscoveryStepReady(std::move(live));
  };
  auto discard = [&] {
    std::error_code ec;
    fs::remove_all(partial, ec);
  };
  try {
    discard();
    fs::create_directories(partial);
    ExecuteRun(request_, registry_, cb, partial);
    ThrowIfStopped(cb.stop, "before the results were kept");
    fs::rename(partial, request_.out);
    running_ = false;
    emit Finished(QString::fromStdString(request_.out));
  } catch (const Stopped&) {
    discard();
    running_ = false;
    emit Cancelled();
  } catch (const std::exception& e) {  // vical::Error, and a library's underneath
    discard();
    running_ = false;
    emit Failed(QString::fromStdString(e.what()));
  }
}

}  // namespace vical::ui

#pragma once
// A run of the pipeline on a worker thread, as the workbench starts it: calibrate, compare,
// discover or detect a dataset into a new output folder, exactly as `vical calibrate|compare|discover|detect` would
// (same profile handling, same files). Its progress, warnings and discovery steps arrive as Qt
// signals (queued to the receiver's thread); Cancel stops it at the next stage, solver iteration,
// image or discovery step boundary. The results are written into "<out>.incomplete" and renamed to
// <out> once complete, so a cancelled or failed run leaves no results folder.
#include <QObject>
#include <QString>
#include <atomic>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/pipeline/controller.h"
#include "ui/models/discovery_model.h"

namespace vical::ui {

struct RunRequest {
  enum class Kind { kCalibrate, kCompare, kDiscover, kDetect };
  Kind kind = Kind::kCalibrate;
  std::string data;     // a dataset folder, .bag or .lcmlog
  std::string profile;  // optional: a profile YAML (its data.path is replaced by `data` where given)
  std::string out;      // the output folder to create; it must not exist yet
  std::vector<std::string> models = {"basic", "intrinsic", "size-effect"};  // kCompare
  // kDetect: the registered detection outputs' options as the command line gives them
  // ({"--overlays", "5"}, a flag with no value: {"--video", ""}); empty: coverage and heat map only.
  std::map<std::string, std::string> detect_options;
  // The CLI command that does the same ("vical compare --data D --out O --profile P").
  std::string CommandLine() const;
};

// The run itself, on the calling thread (what the job runs; tests call it directly): loads the
// profile and the dataset, runs and writes the outputs into `out_dir`. Throws vical::Error on bad
// input and vical::Stopped when `cb.stop` says so.
void ExecuteRun(const RunRequest& request, PluginRegistry* registry, const RunCallbacks& cb, const std::string& out_dir);

class RunJob : public QObject {
  Q_OBJECT
 public:
  // `registry` must outlive the job.
  RunJob(PluginRegistry* registry, RunRequest request, QObject* parent = nullptr);
  ~RunJob() override;  // cancels a running job and waits for its thread

  void Start();   // throws vical::Error if the output folder exists already
  void Cancel();  // asynchronous: Cancelled() follows once the run stopped
  bool Running() const { return running_; }
  void Wait();    // until the worker thread ended
  const RunRequest& Request() const { return request_; }

 signals:
  void Progress(QString stage, double fraction, QString message);
  void Warning(QString text);
  void DiscoveryStepDone(int step, QString accepted, QString decision);
  // The same step in full, for the discovery panel to show while the run goes on.
  void DiscoveryStepReady(std::shared_ptr<const vical::ui::LiveDiscoveryStep> step);
  void Finished(QString out_dir);
  void Failed(QString message);
  void Cancelled();

 private:
  void Work();

  PluginRegistry* registry_;
  RunRequest request_;
  std::atomic<bool> cancel_{false};
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace vical::ui

Q_DECLARE_METATYPE(std::shared_ptr<const vical::ui::LiveDiscoveryStep>)

#pragma once
// The run panel: the dataset, an optional profile and the output folder; Calibrate, Compare and
// Discover start the same run as the CLI on a worker thread (RunJob), with the stage and its
// progress, the warnings as they arrive and Cancel. The error of a failed run is shown here; the
// window stays usable.
#include <QWidget>
#include <map>
#include <memory>

#include "ui/models/run_job.h"

class QCheckBox;
class QLabel;
class QLineEdit;
class QListWidget;
class QProgressBar;
class QPushButton;

namespace vical::ui {

class RunPanel : public QWidget {
  Q_OBJECT
 public:
  RunPanel(PluginRegistry* registry, QWidget* parent = nullptr);
  ~RunPanel() override;
  void SetDataset(const QString& path);
  void SetProfile(const QString& path);
  void SetOutput(const QString& path);
  // A detection output's option for Detect: a flag is on for a non-empty value ("--video", "1"),
  // an option with a value takes it ("--overlays", "5"; "" for none).
  void SetDetectOption(const QString& option, const QString& value);
  // Starts a run; false (with the reason in ErrorText) where it cannot start.
  bool Start(RunRequest::Kind kind);
  // A comparison of `models` (the Compare button runs basic, intrinsic and size-effect).
  bool StartCompare(const std::vector<std::string>& models);
  void Cancel();
  bool Running() const { return job_ && job_->Running(); }
  // Cancels a running job and waits until its thread ended (closing the window).
  void StopAndWait();
  RunJob* Job() { return job_.get(); }
  QString ErrorText() const;
  QString StageText() const;
  int WarningCount() const;

 signals:
  void RunStarted(QString out_dir, int kind);
  void RunFinished(QString out_dir, int kind);
  // A running discovery's step, as soon as it is decided.
  void DiscoveryStepReady(std::shared_ptr<const vical::ui::LiveDiscoveryStep> step);
  void RunEnded();  // finished, failed or cancelled

 private:
  bool StartRequest(RunRequest request);
  void SetRunning(bool running);
  void ShowError(const QString& message);

  PluginRegistry* registry_;
  std::unique_ptr<RunJob> job_;
  QLineEdit *data_, *profile_, *out_;
  QPushButton *calibrate_, *compare_, *discover_, *detect_, *cancel_;
  QProgressBar* progress_;
  QLabel *stage_, *error_, *command_;
  QListWidget* warnings_;
  std::map<QString, QCheckBox*> detect_flags_;
  std::map<QString, QLineEdit*> detect_values_;
};

}  // namespace vical::ui

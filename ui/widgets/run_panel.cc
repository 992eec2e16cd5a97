#include "ui/widgets/run_panel.h"

#include <QCheckBox>
#include <QDir>
#include <QFileDialog>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QProgressBar>
#include <QPushButton>
#include <QVBoxLayout>

#include "core/util/error.h"

namespace vical::ui {

RunPanel::RunPanel(PluginRegistry* registry, QWidget* parent) : QWidget(parent), registry_(registry) {
  auto* layout = new QVBoxLayout(this);
  auto* form = new QFormLayout;
  auto with_browse = [this](QLineEdit* edit, bool folder) {
    auto* row = new QHBoxLayout;
    row->addWidget(edit, 1);
    auto* browse = new QPushButton(QStringLiteral("\u2026"), this);
    connect(browse, &QPushButton::clicked, this, [this, edit, folder] {
      const QString p = folder ? QFileDialog::getExistingDirectory(this, QString(), edit->text())
                               : QFileDialog::getOpenFileName(this, QString(), edit->text());
      if (!p.isEmpty()) edit->setText(p);
    });
    row->addWidget(browse);
    return row;
  };
  data_ = new QLineEdit(this);
  data_->setPlaceholderText(QStringLiteral("dataset folder (ASL or Kalibr layout), .bag or .lcmlog"));
  profile_ = new QLineEdit(this);
  profile_->setPlaceholderText(QStringLiteral("optional: a profile YAML (vical profile check validates it)"));
  out_ = new QLineEdit(this);
  out_->setPlaceholderText(QStringLiteral("a new output folder"));
  form->addRow(QStringLiteral("Dataset"), with_browse(data_, true));
  form->addRow(QStringLiteral("Profile"), with_browse(profile_, false));
  form->addRow(QStringLiteral("Output"), with_browse(out_, true));
  // Detect's extra outputs, as the registered detection outputs offer them ("--overlays N" a
  // number, "--video" a check box): the same options as `vical detect`.
  auto* detect_row = new QHBoxLayout;
  for (const auto& [name, output] : registry_->DetectionOutputs())
    for (const CommandOption& o : output.options) {
      const QString option = QString::fromStdString(o.name);
      const QString tip = QString::fromStdString(name + ": " + o.help);
      if (o.value.empty()) {
        auto* box = new QCheckBox(option, this);
        box->setToolTip(tip);
        detect_row->addWidget(box);
        detect_flags_[option] = box;
      } else {
        detect_row->addWidget(new QLabel(option, this));
        auto* edit = new QLineEdit(this);
        edit->setPlaceholderText(QString::fromStdString(o.value));
        edit->setToolTip(tip);
        edit->setMaximumWidth(80);
        detect_row->addWidget(edit);
        detect_values_[option] = edit;
      }
    }
  detect_row->addStretch(1);
  form->addRow(QStringLiteral("Detect outputs"), detect_row);
  layout->addLayout(form);
  auto* buttons = new QHBoxLayout;
  calibrate_ = new QPushButton(QStringLiteral("Calibrate"), this);
  compare_ = new QPushButton(QStringLiteral("Compare models"), this);
  discover_ = new QPushButton(QStringLiteral("Discover"), this);
  detect_ = new QPushButton(QStringLiteral("Detect"), this);
  cancel_ = new QPushButton(QStringLiteral("Cancel"), this);
  detect_->setToolTip(QStringLiteral("vical detect: the target in every image again, the coverage of each camera"));
  calibrate_->setToolTip(QStringLiteral("vical calibrate: the profile's model"));
  compare_->setToolTip(QStringLiteral("vical compare: basic, intrinsic and size-effect, each with all its effects"));
  discover_->setToolTip(QStringLiteral("vical discover: from the profile's model, add what the data show"));
  cancel_->setToolTip(QStringLiteral("Stops at the next stage, solver iteration or image; writes no results"));
  for (QPushButton* b : {calibrate_, compare_, discover_, detect_, cancel_}) buttons->addWidget(b);
  buttons->addStretch(1);
  layout->addLayout(buttons);
  command_ = new QLabel(this);
  command_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(command_);
  stage_ = new QLabel(QStringLiteral("idle"), this);
  layout->addWidget(stage_);
  progress_ = new QProgressBar(this);
  progress_->setRange(0, 1000);
  layout->addWidget(progress_);
  error_ = new QLabel(this);
  error_->setWordWrap(true);
  error_->setStyleSheet(QStringLiteral("color: #b00000"));
  error_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(error_);
  layout->addWidget(new QLabel(QStringLiteral("Warnings"), this));
  warnings_ = new QListWidget(this);
  warnings_->setWordWrap(true);
  layout->addWidget(warnings_, 1);
  connect(calibrate_, &QPushButton::clicked, this, [this] { Start(RunRequest::Kind::kCalibrate); });
  connect(compare_, &QPushButton::clicked, this, [this] { Start(RunRequest::Kind::kCompare); });
  connect(discover_, &QPushButton::clicked, this, [this] { Start(RunRequest::Kind::kDiscover); });
  connect(detect_, &QPushButton::clicked, this, [this] { Start(RunRequest::Kind::kDetect); });
  connect(cancel_, &QPushButton::clicked, this, [this] { Cancel(); });
  SetRunning(false);
}

RunPanel::~RunPanel() { StopAndWait(); }

void RunPanel::SetDataset(const QString& path) { data_->setText(path); }
void RunPanel::SetProfile(const QString& path) { profile_->setText(path); }
void RunPanel::SetOutput(const QString& path) { out_->setText(path); }
QString RunPanel::ErrorText() const { return error_->text(); }
QString RunPanel::StageText() const { return stage_->text(); }
int RunPanel::WarningCount() const { return warnings_->count(); }

void RunPanel::SetRunning(bool running) {
  for (QPushButton* b : {calibrate_, compare_, discover_, detect_}) b->setEnabled(!running);
  cancel_->setEnabled(running);
}

void RunPanel::ShowError(const QString& message) { error_->setText(message); }

void RunPanel::SetDetectOption(const QString& option, const QString& value) {
  if (auto it = detect_flags_.find(option); it != detect_flags_.end()) it->second->setChecked(!value.isEmpty());
  if (auto it = detect_values_.find(option); it != detect_values_.end()) it->second->setText(value);
}

bool RunPanel::Start(RunRequest::Kind kind) {
  RunRequest request;
  request.kind = kind;
  return StartRequest(request);
}

bool RunPanel::StartCompare(const std::vector<std::string>& models) {
  RunRequest request;
  request.kind = RunRequest::Kind::kCompare;
  request.models = models;
  return StartRequest(request);
}

bool RunPanel::StartRequest(RunRequest request) {
  if (Running()) return false;
  const RunRequest::Kind kind = request.kind;
  request.data = data_->text().trimmed().toStdString();
  request.profile = profile_->text().trimmed().toStdString();
  request.out = out_->text().trimmed().toStdString();
  if (kind == RunRequest::Kind::kDetect) {
    for (const auto& [option, box] : detect_flags_)
      if (box->isChecked()) request.detect_options[option.toStdString()] = "";
    for (const auto& [option, edit] : detect_values_)
      if (!edit->text().trimmed().isEmpty()) request.detect_options[option.toStdString()] = edit->text().trimmed().toStdString();
  }
  error_->clear();
  warnings_->clear();
  if (request.data.empty() && request.profile.empty()) {
    ShowError(QStringLiteral("Give a dataset or a profile that names one."));
    return false;
  }
  if (job_) job_->Wait();
  job_ = std::make_unique<RunJob>(registry_, request);
  RunJob* job = job_.get();
  connect(job, &RunJob::Progress, this, [this](QString stage, double fraction, QString message) {
    stage_->setText(stage + (message.isEmpty() ? QString() : QStringLiteral(": ") + message));
    progress_->setValue(static_cast<int>(1000 * fraction));
  });
  connect(job, &RunJob::Warning, this, [this](QString text) { warnings_->addItem(text); });
  connect(job, &RunJob::DiscoveryStepDone, this, [this](int step, QString accepted, QString decision) {
    warnings_->addItem(QStringLiteral("discovery step %1: %2").arg(step).arg(accepted.isEmpty() ? decision : QStringLiteral("accepted ") + accepted));
  });
  connect(job, &RunJob::DiscoveryStepReady, this, &RunPanel::DiscoveryStepReady);
  connect(job, &RunJob::Finished, this, [this, kind](QString out) {
    job_->Wait();
    SetRunning(false);
    stage_->setText(QStringLiteral("done: ") + out);
    progress_->setValue(1000);
    emit RunFinished(out, static_cast<int>(kind));
    emit RunEnded();
  });
  connect(job, &RunJob::Failed, this, [this](QString message) {
    job_->Wait();
    SetRunning(false);
    stage_->setText(QStringLiteral("failed"));
    ShowError(message);
    emit RunEnded();
  });
  connect(job, &RunJob::Cancelled, this, [this] {
    job_->Wait();
    SetRunning(false);
    stage_->setText(QStringLiteral("cancelled: nothing was written"));
    progress_->setValue(0);
    emit RunEnded();
  });
  try {
    job->Start();
  } catch (const Error& e) {
    ShowError(QString::fromStdString(e.what()));
    return false;
  }
  command_->setText(QStringLiteral("same as: ") + QString::fromStdString(request.CommandLine()));
  stage_->setText(QStringLiteral("starting"));
  SetRunning(true);
  emit RunStarted(QString::fromStdString(request.out), static_cast<int>(kind));
  return true;
}

void RunPanel::Cancel() {
  if (!Running()) return;
  stage_->setText(QStringLiteral("cancelling at the next checkpoint"));
  job_->Cancel();
}

void RunPanel::StopAndWait() {
  if (!job_) return;
  job_->Cancel();
  job_->Wait();
}

}  // namespace vical::ui

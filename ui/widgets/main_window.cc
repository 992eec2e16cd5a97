#include "ui/widgets/main_window.h"

#include <QCloseEvent>
#include <QFileDialog>
#include <QFileInfo>
#include <QLabel>
#include <QMenuBar>
#include <QStatusBar>
#include <QTabWidget>
#include <QVBoxLayout>
#include <filesystem>

#include "core/pipeline/controller.h"
#include "core/util/error.h"
#include "ui/models/opened_path.h"
#include "ui/widgets/comparison_panel.h"
#include "ui/widgets/coverage_panel.h"
#include "ui/widgets/discovery_panel.h"
#include "ui/widgets/frames_panel.h"
#include "ui/widgets/ingest_panel.h"
#include "ui/widgets/profile_panel.h"
#include "ui/widgets/run_panel.h"
#include "ui/widgets/scene_panel.h"

namespace vical::ui {

MainWindow::MainWindow(PluginRegistry* registry, QWidget* parent) : QMainWindow(parent), registry_(registry) {
  setWindowTitle(QStringLiteral("vical workbench"));
  auto* central = new QWidget(this);
  auto* layout = new QVBoxLayout(central);
  error_ = new QLabel(central);
  error_->setWordWrap(true);
  error_->setStyleSheet(QStringLiteral("color: #b00000"));
  error_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  error_->hide();
  layout->addWidget(error_);
  tabs_ = new QTabWidget(central);
  profile_ = new ProfilePanel(registry_, tabs_);
  run_ = new RunPanel(registry_, tabs_);
  comparison_ = new ComparisonPanel(tabs_);
  discovery_ = new DiscoveryPanel(tabs_);
  frames_ = new FramesPanel(tabs_);
  scene_ = new ScenePanel(tabs_);
  ingest_ = new IngestPanel(registry_, tabs_);
  coverage_ = new CoveragePanel(tabs_);
  tabs_->addTab(profile_, QStringLiteral("Profile"));
  tabs_->addTab(run_, QStringLiteral("Run"));
  tabs_->addTab(comparison_, QStringLiteral("Model comparison"));
  tabs_->addTab(discovery_, QStringLiteral("Discovery"));
  tabs_->addTab(frames_, QStringLiteral("Frames"));
  tabs_->addTab(scene_, QStringLiteral("3D"));
  tabs_->addTab(coverage_, QStringLiteral("Coverage"));
  tabs_->addTab(ingest_, QStringLiteral("Live ingest"));
  layout->addWidget(tabs_, 1);
  setCentralWidget(central);
  QMenu* file = menuBar()->addMenu(QStringLiteral("&File"));
  file->addAction(QStringLiteral("Open folder\u2026"), this, [this] {
    const QString p = QFileDialog::getExistingDirectory(this, QStringLiteral("Open a dataset or output folder"));
    if (!p.isEmpty()) Open(p);
  });
  file->addAction(QStringLiteral("Open file\u2026"), this, [this] {
    const QString p = QFileDialog::getOpenFileName(this, QStringLiteral("Open a bag, LCM log, profile or JSON output"));
    if (!p.isEmpty()) Open(p);
  });
  file->addSeparator();
  file->addAction(QStringLiteral("Quit"), this, [this] { close(); });
  connect(run_, &RunPanel::RunFinished, this, [this](QString out, int kind) {
    if (pending_refit_.isEmpty()) {
      Open(out);
      return;
    }
    const QString label = pending_refit_, sub = pending_subfolder_;
    pending_refit_.clear();
    pending_subfolder_.clear();
    try {
      comparison_->AddFit(sub.isEmpty() ? out.toStdString() : (out + "/" + sub).toStdString(), label.toStdString(),
                          pending_same_data_);
      UpdateScene();
      tabs_->setCurrentWidget(comparison_);
      ShowError({});
    } catch (const std::exception& e) {
      ShowError(QString::fromStdString(e.what()));
    }
  });
  // A discovery run shows its steps in the discovery panel as they are decided.
  connect(run_, &RunPanel::RunStarted, this, [this](QString out, int kind) {
    if (kind == static_cast<int>(RunRequest::Kind::kDiscover)) discovery_->BeginLive(out);
  });
  connect(run_, &RunPanel::DiscoveryStepReady, discovery_, &DiscoveryPanel::AddLiveStep);
  connect(run_, &RunPanel::RunEnded, this, [this] {
    // Finished runs were opened (RunFinished) and are no longer live.
    if (discovery_->Data() && discovery_->Data()->live)
      discovery_->EndLive(run_->ErrorText().isEmpty() ? run_->StageText() : run_->ErrorText());
    if (!run_->Running() && !run_->ErrorText().isEmpty()) pending_refit_.clear();
  });
  connect(ingest_, &IngestPanel::CalibrateLog, this, [this](QString log, QString profile, QString out) {
    run_->SetDataset(log);
    run_->SetProfile(profile);
    run_->SetOutput(out);
    if (run_->Start(RunRequest::Kind::kCalibrate)) tabs_->setCurrentWidget(run_);
    else ShowError(run_->ErrorText());
  });
  connect(profile_, &ProfilePanel::UseForRun, this, [this](QString path) {
    run_->SetProfile(path);
    tabs_->setCurrentWidget(run_);
  });
  {
    QStringList models;
    for (const auto& m : registry_->Names(PluginKind::kImuModel)) models << QString::fromStdString(m);
    comparison_->SetModelChoices(models);
  }
  connect(comparison_, &ComparisonPanel::AddModelRequested, this, [this](QString model) { AddModel(model); });
  connect(frames_, &FramesPanel::RefitRequested, this, [this](QString profile, int excluded) {
    const QString model = frames_->Data() ? QFileInfo(QString::fromStdString(frames_->Data()->dir)).fileName() : QString();
    Refit(profile, QStringLiteral("%1 without %2 frames").arg(model).arg(excluded));
  });
  statusBar()->showMessage(QStringLiteral("Open a dataset, a profile or a vical output folder (File > Open)."));
}

bool MainWindow::Refit(const QString& profile, const QString& label) {
  if (run_->Running()) {
    ShowError(QStringLiteral("a run is going: wait for it or cancel it first"));
    return false;
  }
  QString out = profile;
  if (out.endsWith(QStringLiteral(".yaml"))) out.chop(5);
  for (int i = 2; QFileInfo::exists(out); ++i) out = profile.left(profile.size() - 5) + QStringLiteral("-%1").arg(i);
  run_->SetDataset({});
  run_->SetProfile(profile);
  run_->SetOutput(out);
  pending_refit_ = label;
  pending_subfolder_.clear();
  pending_same_data_ = false;
  if (!run_->Start(RunRequest::Kind::kCalibrate)) {
    pending_refit_.clear();
    ShowError(run_->ErrorText());
    return false;
  }
  tabs_->setCurrentWidget(run_);
  return true;
}

bool MainWindow::AddModel(const QString& imu_model) {
  if (run_->Running()) {
    ShowError(QStringLiteral("a run is going: wait for it or cancel it first"));
    return false;
  }
  const ComparisonData* data = comparison_->Data();
  if (!data || data->fits.empty()) {
    ShowError(QStringLiteral("no comparison to add a model to"));
    return false;
  }
  // Beside the comparison: <dir>-<model>.yaml and the run's folder <dir>-<model>/<model>.
  QString base = QString::fromStdString(data->dir) + "-" + imu_model;
  for (int i = 2; QFileInfo::exists(base); ++i) base = QString::fromStdString(data->dir) + QStringLiteral("-%1-%2").arg(imu_model).arg(i);
  try {
    WriteAddedModelProfile(*data, imu_model.toStdString(), *registry_, (base + ".yaml").toStdString());
  } catch (const std::exception& e) {
    ShowError(QString::fromStdString(e.what()));
    return false;
  }
  run_->SetDataset({});
  run_->SetProfile(base + ".yaml");
  run_->SetOutput(base);
  pending_refit_ = imu_model;
  pending_subfolder_ = imu_model;
  pending_same_data_ = true;
  if (!run_->StartCompare({imu_model.toStdString()})) {
    pending_refit_.clear();
    ShowError(run_->ErrorText());
    return false;
  }
  statusBar()->showMessage(QStringLiteral("fitting %1 in the background; it becomes a row once done").arg(imu_model));
  return true;
}

QString MainWindow::ErrorText() const { return error_->isVisible() || !error_->text().isEmpty() ? error_->text() : QString(); }

void MainWindow::ShowError(const QString& message) {
  error_->setText(message);
  error_->setVisible(!message.isEmpty());
}

QWidget* MainWindow::CurrentPanel() const { return tabs_->currentWidget(); }

bool MainWindow::Open(const QString& path) {
  const std::string p = path.toStdString();
  try {
    const PathKind kind = ClassifyPath(p);
    // An output's JSON file opens its folder.
    std::string dir = p;
    if (std::filesystem::is_regular_file(p) && kind != PathKind::kDataset && kind != PathKind::kProfile)
      dir = std::filesystem::path(p).parent_path().string();
    switch (kind) {
      case PathKind::kDataset:
        run_->SetDataset(path);
        if (!path.isEmpty()) {
          // A new folder beside the data: <name>-vical, or -vical-2, -3, ... where that exists.
          const QFileInfo info(path);
          QString out = info.absoluteDir().filePath(info.completeBaseName() + QStringLiteral("-vical"));
          for (int i = 2; QFileInfo::exists(out); ++i)
            out = info.absoluteDir().filePath(info.completeBaseName() + QStringLiteral("-vical-%1").arg(i));
          run_->SetOutput(out);
        }
        tabs_->setCurrentWidget(run_);
        break;
      case PathKind::kProfile:
        CheckProfile(p, registry_);  // vical profile check: throws naming the file and the key or name
        profile_->Load(path);
        run_->SetProfile(path);
        ingest_->SetProfile(path);
        tabs_->setCurrentWidget(run_);
        break;
      case PathKind::kComparison: {
        auto data = std::make_unique<ComparisonData>(LoadComparison(dir));
        // The frames of the best fit (its results folder).
        const std::string best = data->fits.empty() ? std::string() : data->fits[data->best].folder;
        comparison_->SetComparison(std::move(data));
        OpenFrames(best);
        UpdateScene();
        tabs_->setCurrentWidget(comparison_);
        break;
      }
      case PathKind::kResults:
        comparison_->SetComparison(std::make_unique<ComparisonData>(LoadResultsFolder(dir)));
        OpenFrames(dir);
        UpdateScene();
        tabs_->setCurrentWidget(comparison_);
        break;
      case PathKind::kDiscovery:
        discovery_->SetDiscovery(std::make_unique<DiscoveryData>(LoadDiscovery(dir)));
        tabs_->setCurrentWidget(discovery_);
        break;
      case PathKind::kCoverage:
        coverage_->SetCoverage(std::make_unique<CoverageData>(LoadCoverage(dir)));
        tabs_->setCurrentWidget(coverage_);
        break;
    }
    ShowError({});
    statusBar()->showMessage(QStringLiteral("opened %1 (%2)").arg(path, PathKindName(kind)));
    return true;
  } catch (const std::exception& e) {  // vical::Error, and the JSON or YAML library's underneath
    ShowError(QString::fromStdString(e.what()));
    return false;
  }
}

void MainWindow::OpenFrames(const std::string& dir) {
  // Folders written before frame ledgers existed have none: the panel says so.
  if (dir.empty() || !std::filesystem::exists(std::filesystem::path(dir) / "frames.json")) {
    frames_->SetFrames(nullptr);
    return;
  }
  frames_->SetFrames(std::make_unique<FramesData>(LoadFrames(dir)));
}

void MainWindow::UpdateScene() {
  if (!comparison_->Data() || !frames_->Data()) {
    scene_->SetSource(nullptr, nullptr, registry_);
    return;
  }
  // A copy without the plots: the scene needs the fits' estimates only.
  auto fits = std::make_shared<ComparisonData>();
  fits->dir = comparison_->Data()->dir;
  fits->best = comparison_->Data()->best;
  for (const ComparisonFit& f : comparison_->Data()->fits) {
    ComparisonFit c;
    c.fit = f.fit;
    c.label = f.label;
    c.folder = f.folder;
    c.same_data = f.same_data;
    fits->fits.push_back(std::move(c));
  }
  scene_->SetSource(fits, std::make_shared<FramesData>(*frames_->Data()), registry_);
}

QStringList MainWindow::PanelNames() {
  return {QStringLiteral("profile"), QStringLiteral("run"),    QStringLiteral("comparison"),
          QStringLiteral("discovery"), QStringLiteral("frames"), QStringLiteral("3d"), QStringLiteral("coverage"),
          QStringLiteral("ingest")};
}

bool MainWindow::ShowPanel(const QString& name) {
  if (name == QLatin1String("profile")) tabs_->setCurrentWidget(profile_);
  else if (name == QLatin1String("run")) tabs_->setCurrentWidget(run_);
  else if (name == QLatin1String("comparison")) tabs_->setCurrentWidget(comparison_);
  else if (name == QLatin1String("discovery")) tabs_->setCurrentWidget(discovery_);
  else if (name == QLatin1String("frames")) tabs_->setCurrentWidget(frames_);
  else if (name == QLatin1String("3d")) tabs_->setCurrentWidget(scene_);
  else if (name == QLatin1String("coverage")) tabs_->setCurrentWidget(coverage_);
  else if (name == QLatin1String("ingest")) tabs_->setCurrentWidget(ingest_);
  else return false;
  return true;
}

void MainWindow::closeEvent(QCloseEvent* event) {
  // A running job stops at its next checkpoint and writes nothing; the window closes after it.
  if (run_->Running()) statusBar()->showMessage(QStringLiteral("stopping the run\u2026"));
  run_->StopAndWait();
  ingest_->Stop(false);
  event->accept();
}

}  // namespace vical::ui

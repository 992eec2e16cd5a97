#pragma once
// The workbench's window: File > Open (a dataset, profile or output folder), the panels as tabs
// (profile, run, comparison, discovery, frames, 3D, coverage, live ingest) and an error line. Errors never end the program: they are shown
// and the window stays usable.
#include <QMainWindow>

#include "core/pipeline/registry.h"

class QLabel;
class QTabWidget;

namespace vical::ui {

class ComparisonPanel;
class CoveragePanel;
class DiscoveryPanel;
class FramesPanel;
class IngestPanel;
class ProfilePanel;
class RunPanel;
class ScenePanel;

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  explicit MainWindow(PluginRegistry* registry, QWidget* parent = nullptr);
  // Opens `path` (what ClassifyPath says it is) and shows its panel; false with the message in
  // ErrorText where it cannot be opened (the panels keep what they showed).
  bool Open(const QString& path);
  // Shows a panel by its scripted-mode name ("run", "comparison", "discovery"); false for a name
  // this version does not have.
  bool ShowPanel(const QString& name);
  static QStringList PanelNames();
  QString ErrorText() const;
  ComparisonPanel* Comparison() { return comparison_; }
  DiscoveryPanel* Discovery() { return discovery_; }
  RunPanel* Run() { return run_; }
  FramesPanel* Frames() { return frames_; }
  ScenePanel* Scene3d() { return scene_; }
  ProfilePanel* ProfileEditorPanel() { return profile_; }
  IngestPanel* Ingest() { return ingest_; }
  CoveragePanel* Coverage() { return coverage_; }
  // Runs the calibration of `profile` (frames left out) into a new folder beside the fit's; once
  // done it is a new row of the comparison, named `label`. False where it cannot start.
  bool Refit(const QString& profile, const QString& label);
  // Fits `imu_model` on the comparison's data (warm-started from its best fit) in the background;
  // once done it is a new row, compared with the others. False where it cannot start.
  bool AddModel(const QString& imu_model);
  QWidget* CurrentPanel() const;

 protected:
  void closeEvent(QCloseEvent* event) override;

 private:
  void ShowError(const QString& message);
  void OpenFrames(const std::string& dir);  // the frames panel of a results folder
  void UpdateScene();                       // the 3D view of what the comparison and frames panels show

  PluginRegistry* registry_;
  QTabWidget* tabs_;
  RunPanel* run_;
  ComparisonPanel* comparison_;
  DiscoveryPanel* discovery_;
  FramesPanel* frames_;
  ScenePanel* scene_;
  ProfilePanel* profile_;
  IngestPanel* ingest_;
  CoveragePanel* coverage_;
  QLabel* error_;
  // What the run going will be once done: a new row of the comparison (label, its results folder
  // inside the run's output, fitted to the same data); an empty label: other runs (opened).
  QString pending_refit_, pending_subfolder_;
  bool pending_same_data_ = false;
};

}  // namespace vical::ui

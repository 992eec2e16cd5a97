#pragma once
// The workbench's window: File > Open (a dataset, profile or output folder), the panels as tabs
// (run, comparison, discovery) and an error line. Errors never end the program: they are shown
// and the window stays usable.
#include <QMainWindow>

#include "core/pipeline/registry.h"

class QLabel;
class QTabWidget;

namespace vical::ui {

class ComparisonPanel;
class DiscoveryPanel;
class RunPanel;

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
  QWidget* CurrentPanel() const;

 protected:
  void closeEvent(QCloseEvent* event) override;

 private:
  void ShowError(const QString& message);

  PluginRegistry* registry_;
  QTabWidget* tabs_;
  RunPanel* run_;
  ComparisonPanel* comparison_;
  DiscoveryPanel* discovery_;
  QLabel* error_;
};

}  // namespace vical::ui

#pragma once
// The discovery panel: the steps of a run, the candidates of the selected step (statistic, dof,
// p-value, predicted gain, the accepted one bold), the residual plots of the step's model and of
// the model after it side by side, and the diagnosis text.
#include <QWidget>
#include <memory>
#include <vector>

#include "ui/models/discovery_model.h"

class QComboBox;
class QLabel;
class QPlainTextEdit;
class QTableView;
class QGridLayout;

namespace vical::ui {

class PlotWidget;

class DiscoveryPanel : public QWidget {
  Q_OBJECT
 public:
  explicit DiscoveryPanel(QWidget* parent = nullptr);
  void SetDiscovery(std::unique_ptr<DiscoveryData> data);
  // A discovery run writing into `dir` has started: its steps are shown as they are decided
  // (AddLiveStep), the latest selected unless one picked an earlier step.
  void BeginLive(const QString& dir);
  void AddLiveStep(std::shared_ptr<const LiveDiscoveryStep> step);
  // The live run ended without results (cancelled or failed): its steps stay, marked as such.
  void EndLive(const QString& why);
  const DiscoveryData* Data() const { return data_.get(); }
  StepTableModel* Steps() { return &steps_; }
  CandidateTableModel* Candidates() { return &candidates_; }
  QTableView* StepView() { return step_view_; }
  void SelectStep(int step);
  int SelectedStep() const { return candidates_.Step(); }
  // The plots of the selected section: the step's model (before) and the next one's (after).
  const std::vector<PlotWidget*>& Before() const { return before_; }
  const std::vector<PlotWidget*>& After() const { return after_; }

 private:
  void RebuildPlots();
  void UpdateTitle();

  std::unique_ptr<DiscoveryData> data_;
  std::vector<PlotSection> before_plots_, after_plots_;
  StepTableModel steps_;
  CandidateTableModel candidates_;
  QLabel* title_;
  QTableView* step_view_;
  QTableView* candidate_view_;
  QComboBox* section_;
  QGridLayout* plot_grid_;
  QPlainTextEdit* summary_;
  std::vector<PlotWidget*> before_, after_;
};

}  // namespace vical::ui

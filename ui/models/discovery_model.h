#pragma once
// A discovery run as the workbench shows it (no widget code): its steps, the candidates of the
// selected step, the plots of the step's model and of the model after it, and the diagnosis text.
#include <QAbstractTableModel>
#include <string>
#include <vector>

#include "core/io/svg_plot.h"
#include "core/pipeline/run_files.h"

namespace vical::ui {

struct DiscoveryData {
  std::string dir;
  DiscoveryFile file;
  std::string summary;  // discovery.txt: the engineer's account ("" where absent)
  // A run still going: its steps arrive one by one (AppendLiveStep) with their plots here, not
  // in files. Once it finishes, the workbench opens its folder (the final model's certification
  // may still refine the last step's model there).
  bool live = false;
  std::vector<std::vector<PlotSection>> live_plots;  // per step: its model's residual plots
};

// A step of a running discovery as it is decided: the step as discovery.json lists it (written by
// DiscoveryStepJson, read back by ReadDiscoveryStepJson: the same code as the file) and its
// model's residual plots (DiscoveryStepPlots: what plots/step-<k>.json will hold).
struct LiveDiscoveryStep {
  DiscoveryFileStep step;
  std::vector<PlotSection> plots;
};

// The live view of a run writing into `dir`: no steps yet.
DiscoveryData LiveDiscovery(const std::string& dir);
void AppendLiveStep(DiscoveryData* data, const LiveDiscoveryStep& step);

// Reads <dir>/discovery.json and discovery.txt; throws vical::Error naming the file and key.
DiscoveryData LoadDiscovery(const std::string& dir);

// The residual plots of step k's model (plots/step-<k+1>.json) and of the model after it (the
// next step's, or plots/final.json after the last step). Empty where the folder has none (written
// before the per-step plots existed), and after the latest step of a live run.
std::vector<PlotSection> StepPlotsBefore(const DiscoveryData& data, int step);
std::vector<PlotSection> StepPlotsAfter(const DiscoveryData& data, int step);

// One row per step: the model tested, its cost and BIC, the accepted effect, the measured gain and
// the decision. DisplayRole text; UserRole the number (NaN where none) as discovery.json has it.
class StepTableModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  enum Column { kStep, kModel, kEffects, kParameters, kCost, kBic, kAccepted, kDeltaCost, kDeltaBic, kDecision, kColumnCount };
  explicit StepTableModel(QObject* parent = nullptr);
  void SetData(const DiscoveryData* data);
  // Around appending a step to the data (a live run): the views insert its row.
  void BeginAppend();
  void EndAppend();
  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  QVariant headerData(int section, Qt::Orientation orientation, int role) const override;

 private:
  const DiscoveryData* data_ = nullptr;
};

// The candidates of one step, most significant first: statistic, dof, p-value, Holm-adjusted
// log10 p, predicted gain, and whether it was accepted.
class CandidateTableModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  enum Column { kEffect, kStatistic, kDof, kPValue, kLog10PAdjusted, kPredictedGain, kAccepted, kColumnCount };
  explicit CandidateTableModel(QObject* parent = nullptr);
  void SetData(const DiscoveryData* data);
  void SetStep(int step);
  int Step() const { return step_; }
  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  QVariant headerData(int section, Qt::Orientation orientation, int role) const override;

 private:
  const DiscoveryData* data_ = nullptr;
  int step_ = -1;
};

}  // namespace vical::ui

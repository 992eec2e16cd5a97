#pragma once
// The model comparison panel: the table of fits (a check box per row overlays the fit in every
// plot), the parameter table (value +- sigma per fit, differences beyond the combined sigma
// highlighted) and the plots of one sensor section, every visible fit overlaid.
#include <QWidget>
#include <memory>
#include <vector>

#include "ui/models/comparison_model.h"

class QComboBox;
class QTableView;
class QLabel;
class QVBoxLayout;

namespace vical::ui {

class PlotWidget;

class ComparisonPanel : public QWidget {
  Q_OBJECT
 public:
  explicit ComparisonPanel(QWidget* parent = nullptr);
  void SetComparison(std::unique_ptr<ComparisonData> data);  // nullptr: nothing opened
  // Adds a refit's results folder as a new row (the rows shown stay); throws vical::Error naming
  // the file where it cannot be read.
  void AddFit(const std::string& dir, const std::string& label, bool same_data = false);
  // The IMU models "Fit and add" offers (the registry's).
  void SetModelChoices(const QStringList& models);

 signals:
  // The user asked to fit `model` on the comparison's data and add it as a row.
  void AddModelRequested(QString model);

 public:
  const ComparisonData* Data() const { return data_.get(); }
  FitTableModel* Fits() { return &fits_; }
  ParameterTableModel* Parameters() { return &parameters_; }
  QTableView* FitView() { return fit_view_; }
  // The plots of the selected section, in order.
  const std::vector<PlotWidget*>& Plots() const { return plots_; }
  void SelectSection(const QString& title);
  // The difference section's two fits (rows).
  void SelectDifference(int a, int b);
  QStringList Sections() const;

 private:
  void RebuildPlots();

  std::unique_ptr<ComparisonData> data_;
  FitTableModel fits_;
  ParameterTableModel parameters_;
  QLabel* title_;
  QTableView* fit_view_;
  QTableView* parameter_view_;
  QComboBox* section_;
  QComboBox* add_model_;
  QComboBox *diff_a_, *diff_b_;  // the two fits of the difference section
  QVBoxLayout* plot_layout_;
  std::vector<PlotWidget*> plots_;
};

}  // namespace vical::ui

#pragma once
// The model comparison as the workbench shows it (no widget code): a finished comparison
// (comparison.json and each fit's results folder) as a table of fits with a check box per row, a
// table of every parameter's value +- sigma per fit, and each plot of the fits' plots.json with the
// checked fits overlaid.
#include <QAbstractTableModel>
#include <optional>
#include <string>
#include <vector>

#include "core/io/svg_plot.h"
#include "core/pipeline/registry.h"
#include "core/pipeline/run_files.h"

namespace vical::ui {

// One fit of the comparison with its plots (its results folder's plots.json; empty where absent).
struct ComparisonFit {
  ComparedFit fit;
  std::string label;        // the row's name: the IMU model, or what a refit changed ("basic, 12 frames fewer")
  bool same_data = true;    // fitted to the comparison's data (a refit without some frames is not:
                            // its cost and BIC are not comparable, its DeltaBIC is not shown)
  std::string folder;                // its results folder
  std::vector<PlotSection> plots;
};

struct ComparisonData {
  std::string dir;
  std::vector<ComparisonFit> fits;
  size_t best = 0;  // the fit with the lowest BIC
};

// Reads <dir>/comparison.json and every fit's <dir>/<imu_model>/plots.json. Throws vical::Error
// naming the file (and the key) that is missing or damaged.
ComparisonData LoadComparison(const std::string& dir);
// A single calibration's folder (results.json, plots.json) as a comparison of one fit (k, AIC and
// BIC are not in results.json: NaN and 0).
ComparisonData LoadResultsFolder(const std::string& dir);
// Appends the fit of results folder `dir` as a row named `label`: a refit on other data (frames
// left out; `same_data` false: its BIC is not compared) or another model on the same data.
void AddResultsFolder(ComparisonData* data, const std::string& dir, const std::string& label, bool same_data = false);

// The profile that fits `imu_model` (every effect of it) on the comparison's data, warm-started
// from the best fit: its run's profile.yaml with the model replaced and init.T_cam_imu and
// init.timeshift_cam_imu set to the best fit's estimate (so the initialisation starts there
// instead of aligning rotations and cross-correlating). Written to `path`; throws vical::Error
// where the best fit's folder has no profile.yaml or the model is unknown.
void WriteAddedModelProfile(const ComparisonData& data, const std::string& imu_model, const PluginRegistry& registry,
                            const std::string& path);

// The colour a fit is drawn in, by its row (the same in the table and every plot).
std::string FitColour(size_t row);

// The table of fits: one row per fit, a check box in the first column that says whether the fit is
// drawn in the plots. Qt::DisplayRole gives text, Qt::UserRole the number behind it (NaN where there
// is none) exactly as comparison.json has it.
class FitTableModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  enum Column {
    kModel, kEffects, kParameters, kFinalCost, kNeg2LogLikelihood, kAic, kBic, kDeltaBic, kCameraRms, kGyroRms, kAccelRms,
    kTranslation, kTimeOffset, kConverged, kWallTime, kColumnCount
  };
  explicit FitTableModel(QObject* parent = nullptr);
  void SetData(const ComparisonData* data);  // not owned; must outlive the model or be reset
  std::vector<bool> Visible() const { return visible_; }
  void SetVisible(int row, bool visible);

  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  QVariant headerData(int section, Qt::Orientation orientation, int role) const override;
  bool setData(const QModelIndex& index, const QVariant& value, int role) override;
  Qt::ItemFlags flags(const QModelIndex& index) const override;

 signals:
  void VisibilityChanged();

 private:
  const ComparisonData* data_ = nullptr;
  std::vector<bool> visible_;
};

// Every estimated parameter component (rows) of every fit (columns) as value +- sigma. A rotation
// (a quaternion with a 3-vector sigma) is shown as its rotation vector from the best fit's
// [rad]. A cell is highlighted (Differs) where it differs from the best fit's by more than the two
// sigmas combined, sqrt(sigma^2 + sigma_best^2).
class ParameterTableModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  explicit ParameterTableModel(QObject* parent = nullptr);
  void SetData(const ComparisonData* data);

  struct Cell {
    bool present = false;
    double value = NAN, sigma = NAN;
    bool differs = false;  // from the best fit's, beyond the combined sigma
  };
  struct Row {
    std::string parameter, unit;
    int component = 0;
    bool rotation = false;  // value: rotation vector from the best fit's rotation
    std::vector<Cell> cells;  // one per fit
  };
  const std::vector<Row>& Rows() const { return rows_; }

  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  QVariant headerData(int section, Qt::Orientation orientation, int role) const override;

 private:
  const ComparisonData* data_ = nullptr;
  std::vector<Row> rows_;
};

// The names of every plot of the fits, in the order of their sections, with the section title
// ("Gyroscope / gyroscope-residual-x").
struct PlotEntry {
  std::string section, name, title;
};
std::vector<PlotEntry> PlotEntries(const ComparisonData& data);

// Plot `name` with the series of every visible fit. With one fit visible its series keep their
// colours; with more, each fit's series are drawn in its FitColour, labelled "<model>: <label>",
// and the caption says which colour is which fit. nullopt where no visible fit has the plot.
std::optional<Plot> OverlayPlot(const ComparisonData& data, const std::vector<bool>& visible, const std::string& name);

// Fit a's IMU residuals minus fit b's, every sample both have (fits of the same data share their
// samples): the difference of their predictions, per sensor. From each fit's imu-residuals.csv;
// throws vical::Error naming a fit whose folder has none.
struct ResidualDifference {
  std::string sensor;
  std::vector<double> t_s;
  std::vector<Eigen::Vector3d> difference;  // residual_a - residual_b = predicted_a - predicted_b
  double sigma_a = NAN;                     // fit a's noise model, for scale
};
std::vector<ResidualDifference> ResidualDifferences(const ComparisonData& data, size_t a, size_t b);
// The same as plots, one per sensor and axis (decimated for drawing, every spike kept), with fit
// a's +-3 sigma noise band for scale.
std::vector<Plot> ResidualDifferencePlots(const ComparisonData& data, size_t a, size_t b);
inline const char* kDifferenceSection = "Difference of two fits";

}  // namespace vical::ui

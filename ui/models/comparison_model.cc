#include "ui/models/comparison_model.h"

#include <Eigen/Geometry>
#include <QBrush>
#include <QColor>
#include <QFont>
#include <filesystem>
#include <set>

#include "core/pipeline/compare.h"
#include "core/pipeline/imu_residuals.h"
#include "core/pipeline/profile.h"
#include "core/util/atomic_file.h"
#include "core/pipeline/plots_json.h"
#include "core/pipeline/results_reader.h"
#include "core/util/error.h"
#include "ui/models/format.h"

namespace vical::ui {

namespace fs = std::filesystem;

ComparisonData LoadComparison(const std::string& dir) {
  const fs::path root(dir);
  const fs::path json = root / "comparison.json";
  if (!fs::exists(json)) VICAL_THROW(dir << ": no comparison.json here (not the output of vical compare)");
  ComparisonData d;
  d.dir = dir;
  for (ComparedFit& f : ReadComparisonJson(json.string()).models) {
    ComparisonFit fit;
    fit.folder = (root / f.imu_model).string();
    const fs::path plots = root / f.imu_model / "plots.json";
    if (fs::exists(plots)) fit.plots = ReadPlotsJson(plots.string());
    fit.label = f.imu_model;
    fit.fit = std::move(f);
    d.fits.push_back(std::move(fit));
  }
  for (size_t i = 1; i < d.fits.size(); ++i)
    if (d.fits[i].fit.bic < d.fits[d.best].fit.bic) d.best = i;
  return d;
}

ComparisonData LoadResultsFolder(const std::string& dir) {
  const fs::path root(dir);
  const ResultsFile r = ReadResultsJson((root / "results.json").string());
  if (!r.has_calibration) VICAL_THROW(dir << "/results.json: the run produced no calibration: "
                                          << (r.invalid_reasons.empty() ? "" : r.invalid_reasons.front()));
  ComparisonFit fit;
  ComparedFit& f = fit.fit;
  f.imu_model = r.imu_model;
  f.camera_error = r.camera_error;
  f.effects = r.effects;
  f.final_cost = r.solver_final_cost;
  f.converged = r.solver_converged;
  auto residual = [&](const char* key) {
    const auto it = r.residuals.find(key);
    return it == r.residuals.end() ? NAN : it->second;
  };
  f.reprojection_px_rms = residual("reprojection_px_rms");
  f.direct_levels_rms = residual("direct_levels_rms");
  f.gyro_rad_s_rms = residual("gyro_rad_s_rms");
  f.accel_m_s2_rms = residual("accel_m_s2_rms");
  // The same likelihood and criteria as vical compare's (compare.h), from the file's parts.
  f.num_parameters = r.num_parameters;
  for (const auto& n : r.noise_levels) f.num_measurements += static_cast<long long>(n.components);
  int levels = 0;
  f.neg2_log_likelihood = RelativeNeg2LogLikelihood(r.solver_final_cost, r.noise_levels, r.noise_levels_used, &levels);
  if (f.num_parameters > 0 && f.num_measurements > 0) {
    const int k = f.num_parameters + levels;
    f.aic = f.neg2_log_likelihood + 2.0 * k;
    f.bic = f.neg2_log_likelihood + k * std::log(static_cast<double>(f.num_measurements));
  } else {
    f.aic = f.bic = NAN;
  }
  f.T_cam_imu = r.T_cam_imu;
  f.timeshift_cam_imu_s = r.timeshift_cam_imu_s;
  f.sigma_translation_m = r.sigma_translation_m;
  f.sigma_rotation_rad = r.sigma_rotation_rad;
  f.sigma_timeshift_s = r.sigma_timeshift_s;
  f.parameters = r.parameters;
  fit.folder = dir;
  fit.label = f.imu_model;
  if (fs::exists(root / "plots.json")) fit.plots = ReadPlotsJson((root / "plots.json").string());
  ComparisonData d;
  d.dir = dir;
  d.fits.push_back(std::move(fit));
  return d;
}

void AddResultsFolder(ComparisonData* data, const std::string& dir, const std::string& label, bool same_data) {
  ComparisonData one = LoadResultsFolder(dir);
  ComparisonFit& fit = one.fits.front();
  fit.label = label;
  fit.same_data = same_data || data->fits.empty();
  const bool compared = fit.same_data;
  data->fits.push_back(std::move(fit));
  if (compared)
    for (size_t i = 0; i < data->fits.size(); ++i)
      if (data->fits[i].same_data && data->fits[i].fit.bic < data->fits[data->best].fit.bic) data->best = i;
}

void WriteAddedModelProfile(const ComparisonData& data, const std::string& imu_model, const PluginRegistry& registry,
                            const std::string& path) {
  if (data.fits.empty()) VICAL_THROW("no comparison to add a model to");
  const ComparisonFit& best = data.fits[data.best];
  const fs::path profile = fs::path(best.folder) / "profile.yaml";
  if (!fs::exists(profile))
    VICAL_THROW(best.folder << ": no profile.yaml (written by vical since the workbench exists): the data cannot be fitted again");
  Profile p = WithImuModel(LoadProfile(profile.string()), imu_model, registry);
  p.init.T_cam_imu = Pose::FromMatrix(best.fit.T_cam_imu);
  p.init.timeshift_cam_imu_s = best.fit.timeshift_cam_imu_s;
  WriteFileAtomically(path, ProfileToYaml(WithAbsolutePaths(p)));
}

std::string FitColour(size_t row) {
  static const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf"};
  return kColours[row % (sizeof kColours / sizeof kColours[0])];
}

// ---- the table of fits ----

FitTableModel::FitTableModel(QObject* parent) : QAbstractTableModel(parent) {}

void FitTableModel::SetData(const ComparisonData* data) {
  beginResetModel();
  data_ = data;
  visible_.assign(data ? data->fits.size() : 0, true);
  endResetModel();
  emit VisibilityChanged();
}

void FitTableModel::SetVisible(int row, bool visible) {
  if (row < 0 || row >= static_cast<int>(visible_.size()) || visible_[row] == visible) return;
  visible_[row] = visible;
  const QModelIndex i = index(row, kModel);
  emit dataChanged(i, i, {Qt::CheckStateRole});
  emit VisibilityChanged();
}

int FitTableModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() || !data_ ? 0 : static_cast<int>(data_->fits.size());
}
int FitTableModel::columnCount(const QModelIndex& parent) const { return parent.isValid() ? 0 : kColumnCount; }

QVariant FitTableModel::headerData(int section, Qt::Orientation orientation, int role) const {
  static const ColumnHeader kColumns[] = {
      {"model", "The IMU model of the fit; the check box draws it in the plots (in its colour)."},
      {"effects", "The effects estimated in this fit."},
      {"k", "Estimated parameters (tangent dimensions, splines included)."},
      {"final cost", "1/2 the sum of squared whitened residuals at the optimum, at the fit's own noise weights."},
      {"-2 ln L", "-2 ln L relative to the profile's noise levels: 2 cost + sum_k n_k ln(sigma_k^2/sigma_k0^2) where the fit "
       "estimated its noise levels (it compares models; the cost alone does not)."},
      {"AIC", "-2 ln L + 2 k (k with the estimated noise levels)."},
      {"BIC", "-2 ln L + k ln n, n the number of scalar residuals."},
      {"\u0394BIC", "BIC minus the lowest BIC of the comparison: below -10 strongly favours the lower."},
      {"camera RMS", "RMS of the camera error's residuals: the corners' reprojection errors [px], or the direct error's grey "
       "levels."},
      {"gyro RMS [rad/s]", "RMS of the gyroscope residuals."},
      {"accel RMS [m/s\u00b2]", "RMS of the accelerometer residuals."},
      {"T_cam_imu translation [mm]", "Translation of T_cam_imu (x, y, z) with its 1-sigma."},
      {"time offset [ms]", "timeshift_cam_imu (t_imu = t_cam + timeshift) with its 1-sigma."},
      {"converged", "Whether the solver converged."},
      {"time [s]", "The fit's wall time."}};
  static_assert(sizeof(kColumns) / sizeof(kColumns[0]) == kColumnCount, "a header per column");
  return HeaderOf(kColumns, section, orientation, role);
}

QVariant FitTableModel::data(const QModelIndex& index, int role) const {
  if (!data_ || !index.isValid() || index.row() >= rowCount()) return {};
  const ComparedFit& f = data_->fits[index.row()].fit;
  const double best_bic = data_->fits[data_->best].fit.bic;
  auto number = [&](int column) -> double {
    switch (column) {
      case kParameters: return f.num_parameters;
      case kFinalCost: return f.final_cost;
      case kNeg2LogLikelihood: return f.neg2_log_likelihood;
      case kAic: return f.aic;
      case kBic: return f.bic;
      case kDeltaBic: return data_->fits[index.row()].same_data ? f.bic - best_bic : NAN;
      case kCameraRms: return std::isnan(f.reprojection_px_rms) ? f.direct_levels_rms : f.reprojection_px_rms;
      case kGyroRms: return f.gyro_rad_s_rms;
      case kAccelRms: return f.accel_m_s2_rms;
      case kTimeOffset: return f.timeshift_cam_imu_s;
      case kWallTime: return f.wall_s;
      default: return NAN;
    }
  };
  const int c = index.column();
  if (role == Qt::CheckStateRole && c == kModel) return visible_[index.row()] ? Qt::Checked : Qt::Unchecked;
  if (role == Qt::DecorationRole && c == kModel) return QColor(QString::fromStdString(FitColour(index.row())));
  if (role == Qt::UserRole) {
    if (c == kConverged) return f.converged;
    if (c == kModel) return QString::fromStdString(data_->fits[index.row()].label);
    return number(c);
  }
  if (role == Qt::FontRole && static_cast<size_t>(index.row()) == data_->best) {
    QFont bold;
    bold.setBold(true);
    return bold;
  }
  if (role == Qt::ToolTipRole && static_cast<size_t>(index.row()) == data_->best)
    return QStringLiteral("the fit with the lowest BIC");
  if (role == Qt::ToolTipRole && index.column() == kEffects) return data(index, Qt::DisplayRole);
  if (role == Qt::ToolTipRole && !data_->fits[index.row()].same_data)
    return QStringLiteral("fitted to other data (frames left out): its cost and BIC are not comparable with the others'");
  if (role != Qt::DisplayRole) return {};
  switch (c) {
    case kModel: return QString::fromStdString(data_->fits[index.row()].label);
    case kEffects: {
      QStringList e;
      for (const auto& x : f.effects) e << QString::fromStdString(x);
      return e.join(", ");
    }
    case kParameters: return QString::number(f.num_parameters);
    case kFinalCost:
    case kNeg2LogLikelihood:
    case kAic:
    case kBic: return QString::number(number(c), 'f', 1);
    case kDeltaBic: return std::isfinite(number(c)) ? QString::number(number(c), 'f', 1) : QStringLiteral("-");
    case kCameraRms:
      if (std::isnan(number(c))) return Number(number(c), 4);
      return Number(number(c), 4) + (std::isnan(f.reprojection_px_rms) ? QStringLiteral(" levels") : QStringLiteral(" px"));
    case kGyroRms:
    case kAccelRms: return Number(number(c), 4);
    case kTranslation: {
      QStringList parts;
      for (int k = 0; k < 3; ++k) parts << ValueSigma(1e3 * f.T_cam_imu(k, 3), 1e3 * f.sigma_translation_m[k]);
      return parts.join(", ");
    }
    case kTimeOffset: return ValueSigma(1e3 * f.timeshift_cam_imu_s, 1e3 * f.sigma_timeshift_s);
    case kConverged: return f.converged ? QStringLiteral("yes") : QStringLiteral("no");
    case kWallTime: return Number(f.wall_s, 3);
  }
  return {};
}

bool FitTableModel::setData(const QModelIndex& index, const QVariant& value, int role) {
  if (role != Qt::CheckStateRole || index.column() != kModel) return false;
  SetVisible(index.row(), value.toInt() == Qt::Checked);
  return true;
}

Qt::ItemFlags FitTableModel::flags(const QModelIndex& index) const {
  Qt::ItemFlags f = QAbstractTableModel::flags(index);
  if (index.column() == kModel) f |= Qt::ItemIsUserCheckable;
  return f;
}

// ---- the parameter table ----

ParameterTableModel::ParameterTableModel(QObject* parent) : QAbstractTableModel(parent) {}

namespace {

const ParameterEstimate* Find(const ComparedFit& f, const std::string& name) {
  for (const auto& p : f.parameters)
    if (p.name == name) return &p;
  return nullptr;
}

bool IsRotation(const ParameterEstimate& p) { return p.value.size() == 4 && p.sigma.size() == 3; }

Eigen::Quaterniond Quaternion(const ParameterEstimate& p) {  // stored x, y, z, w (Eigen's order)
  return Eigen::Quaterniond(p.value[3], p.value[0], p.value[1], p.value[2]).normalized();
}

}  // namespace

void ParameterTableModel::SetData(const ComparisonData* data) {
  beginResetModel();
  data_ = data;
  rows_.clear();
  if (data && !data->fits.empty()) {
    // The parameters in the order of first appearance over the fits.
    std::vector<std::string> names;
    std::set<std::string> seen;
    for (const auto& fit : data->fits)
      for (const auto& p : fit.fit.parameters)
        if (seen.insert(p.name).second) names.push_back(p.name);
    const ComparedFit& best = data->fits[data->best].fit;
    for (const auto& name : names) {
      // The layout from the first fit that has it.
      const ParameterEstimate* any = nullptr;
      for (const auto& fit : data->fits)
        if ((any = Find(fit.fit, name))) break;
      const bool rotation = IsRotation(*any);
      const int n = static_cast<int>(any->sigma.size());
      const ParameterEstimate* b = Find(best, name);
      for (int k = 0; k < n; ++k) {
        Row row{name, any->unit, k, rotation, {}};
        for (const auto& fit : data->fits) {
          Cell cell;
          const ParameterEstimate* p = Find(fit.fit, name);
          if (p && p->sigma.size() == n && IsRotation(*p) == rotation) {
            cell.present = true;
            cell.sigma = p->sigma[k];
            double diff = NAN, sigma_best = NAN;
            if (rotation) {
              if (b) {
                const Eigen::AngleAxisd d(Quaternion(*b).inverse() * Quaternion(*p));
                cell.value = (d.angle() * d.axis())[k];
                diff = cell.value;
              }
            } else {
              cell.value = p->value[k];
              if (b && b->value.size() == p->value.size()) diff = p->value[k] - b->value[k];
            }
            if (b && b->sigma.size() == n) sigma_best = b->sigma[k];
            const double combined = std::sqrt(cell.sigma * cell.sigma + sigma_best * sigma_best);
            cell.differs = std::isfinite(diff) && std::isfinite(combined) && std::abs(diff) > combined;
          }
          row.cells.push_back(cell);
        }
        rows_.push_back(std::move(row));
      }
    }
  }
  endResetModel();
}

int ParameterTableModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : static_cast<int>(rows_.size());
}
int ParameterTableModel::columnCount(const QModelIndex& parent) const {
  return parent.isValid() || !data_ ? 0 : static_cast<int>(data_->fits.size());
}

QVariant ParameterTableModel::headerData(int section, Qt::Orientation orientation, int role) const {
  if (!data_) return {};
  if (orientation == Qt::Horizontal) {
    if (section < 0 || section >= columnCount()) return {};
    if (role == Qt::DisplayRole) return QString::fromStdString(data_->fits[section].label);
    if (role == Qt::ToolTipRole)
      return QStringLiteral("value \u00b1 1-sigma; highlighted where it differs from the best fit's (lowest BIC) by "
                            "more than sqrt(sigma\u00b2 + sigma_best\u00b2)");
    return {};
  }
  if (section < 0 || section >= rowCount()) return {};
  const Row& r = rows_[section];
  if (role == Qt::DisplayRole)
    return QString::fromStdString(r.parameter) + QStringLiteral("[%1]").arg(r.component) +
           (r.rotation ? QStringLiteral(" \u03b4 vs best") : QString()) +
           (r.unit.empty() ? QString() : QStringLiteral(" [") + QString::fromStdString(r.unit) + "]");
  if (role == Qt::ToolTipRole && r.rotation)
    return QStringLiteral("rotation vector from the best fit's rotation (its own row reads 0)");
  return {};
}

QVariant ParameterTableModel::data(const QModelIndex& index, int role) const {
  if (!index.isValid() || index.row() >= rowCount() || index.column() >= columnCount()) return {};
  const Cell& c = rows_[index.row()].cells[index.column()];
  if (!c.present) return role == Qt::DisplayRole ? QVariant(QStringLiteral("-")) : QVariant();
  switch (role) {
    case Qt::DisplayRole: return ValueSigma(c.value, c.sigma);
    case Qt::UserRole: return c.value;
    case Qt::UserRole + 1: return c.sigma;
    case Qt::BackgroundRole: return c.differs ? QVariant(QBrush(QColor(255, 220, 160))) : QVariant();
    case Qt::ToolTipRole:
      return c.differs ? QStringLiteral("differs from the best fit by more than the combined sigma") : QVariant();
  }
  return {};
}

// ---- plots ----

std::vector<PlotEntry> PlotEntries(const ComparisonData& data) {
  std::vector<PlotEntry> out;
  std::set<std::string> seen;
  for (const auto& fit : data.fits)
    for (const auto& s : fit.plots)
      for (const auto& p : s.plots)
        if (seen.insert(p.name).second)
          out.push_back({s.title, p.name, p.options.title.empty() ? p.name : p.options.title});
  return out;
}

std::optional<Plot> OverlayPlot(const ComparisonData& data, const std::vector<bool>& visible, const std::string& name) {
  std::vector<std::pair<size_t, const Plot*>> shown;
  for (size_t i = 0; i < data.fits.size(); ++i) {
    if (i >= visible.size() || !visible[i]) continue;
    for (const auto& s : data.fits[i].plots)
      for (const auto& p : s.plots)
        if (p.name == name) shown.push_back({i, &p});
  }
  if (shown.empty()) return std::nullopt;
  Plot out = *shown.front().second;
  if (shown.size() == 1) {
    out.caption += " Fit: " + data.fits[shown.front().first].label + ".";
    return out;
  }
  out.series.clear();
  out.heatmap.reset();  // a heat map cannot be overlaid: each fit's is in its own results folder
  std::string legend = " Colours: ";
  // A series of the measurements (labelled "measured ...") is the same for every fit of the same
  // data: drawn once, in grey, from the first fit shown.
  for (size_t k = 0; k < shown.size(); ++k) {
    const auto& [i, p] = shown[k];
    const std::string& model = data.fits[i].label;
    legend += (k ? ", " : "") + model + " " + FitColour(i);
    for (PlotSeries s : p->series) {
      if (s.label.rfind("measured", 0) == 0) {
        if (k > 0 && data.fits[i].same_data) continue;
        s.color = "#9a9a9a";
        out.series.push_back(std::move(s));
        continue;
      }
      s.color = FitColour(i);
      if (!s.label.empty()) s.label = model + ": " + s.label;
      out.series.push_back(std::move(s));
    }
  }
  out.caption += legend + " (the fit's colour in the table); measurements in grey.";
  return out;
}

// ---- the difference of two fits ----

std::vector<ResidualDifference> ResidualDifferences(const ComparisonData& data, size_t a, size_t b) {
  if (a >= data.fits.size() || b >= data.fits.size()) VICAL_THROW("no fit " << std::max(a, b) << " in the comparison");
  auto load = [&](size_t i) {
    const fs::path p = fs::path(data.fits[i].folder) / "imu-residuals.csv";
    if (!fs::exists(p)) VICAL_THROW(data.fits[i].folder << ": no imu-residuals.csv (written by vical since the workbench can subtract fits)");
    return ReadImuResiduals(p.string());
  };
  const std::vector<ImuResidualSeries> ra = load(a), rb = load(b);
  std::vector<ResidualDifference> out;
  for (const ImuResidualSeries& x : ra) {
    const ImuResidualSeries* y = nullptr;
    for (const auto& s : rb)
      if (s.sensor == x.sensor) y = &s;
    if (!y) continue;
    ResidualDifference d{x.sensor, {}, {}, x.sigma};
    // The samples both have, in time order (1 us tolerance: the times are the same samples').
    for (size_t i = 0, j = 0; i < x.t_s.size() && j < y->t_s.size();) {
      if (std::abs(x.t_s[i] - y->t_s[j]) < 1e-6) {
        d.t_s.push_back(x.t_s[i]);
        d.difference.push_back(x.residual[i] - y->residual[j]);
        ++i, ++j;
      } else if (x.t_s[i] < y->t_s[j]) {
        ++i;
      } else {
        ++j;
      }
    }
    out.push_back(std::move(d));
  }
  return out;
}

std::vector<Plot> ResidualDifferencePlots(const ComparisonData& data, size_t a, size_t b) {
  std::vector<Plot> plots;
  const std::string la = data.fits.at(a).label, lb = data.fits.at(b).label;
  for (const ResidualDifference& d : ResidualDifferences(data, a, b)) {
    const char* unit = d.sensor == "gyroscope" ? "rad/s" : "m/s^2";
    for (int k = 0; k < 3; ++k) {
      Plot p;
      const std::string axis(1, "xyz"[k]);
      p.name = "difference-" + d.sensor + "-" + axis;
      p.options.title = d.sensor + " " + axis + ": residual of " + la + " minus " + lb;
      p.options.x_label = "time [s]";
      p.options.y_label = unit;
      p.options.symmetric_y = true;
      std::vector<double> y(d.t_s.size());
      for (size_t i = 0; i < y.size(); ++i) y[i] = d.difference[i][k];
      PlotSeries band{"+-3 sigma of " + la + "'s noise", {}, {}, {}, "#9a9a9a", SeriesStyle::kBand};
      if (!d.t_s.empty()) {
        band.x = {d.t_s.front(), d.t_s.back()};
        band.y = {-3 * d.sigma_a, -3 * d.sigma_a};
        band.y_hi = {3 * d.sigma_a, 3 * d.sigma_a};
      }
      PlotSeries diff{la + " - " + lb, {}, {}, {}, FitColour(a), SeriesStyle::kLine};
      EnvelopeDecimate(d.t_s, y, 1000, &diff.x, &diff.y);
      p.series = {band, diff};
      p.caption = "Every sample's residual of " + la + " minus that of " + lb +
                  " on the same samples: the difference of the two models' predictions (drawn as each 1/1000 of "
                  "the recording's minimum and maximum). Inside the grey band (+-3 sigma of the noise) the two "
                  "predict alike; a pattern outside it is what one model explains and the other does not.";
      plots.push_back(std::move(p));
    }
  }
  return plots;
}

}  // namespace vical::ui

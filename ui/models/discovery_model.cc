#include "ui/models/discovery_model.h"

#include <QFont>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/pipeline/plots_json.h"
#include "core/util/error.h"
#include "ui/models/format.h"

namespace vical::ui {

namespace fs = std::filesystem;

DiscoveryData LoadDiscovery(const std::string& dir) {
  const fs::path json = fs::path(dir) / "discovery.json";
  if (!fs::exists(json)) VICAL_THROW(dir << ": no discovery.json here (not the output of vical discover)");
  DiscoveryData d;
  d.dir = dir;
  d.file = ReadDiscoveryJson(json.string());
  std::ifstream txt(fs::path(dir) / "discovery.txt");
  if (txt) {
    std::stringstream s;
    s << txt.rdbuf();
    d.summary = s.str();
  }
  return d;
}

namespace {

std::vector<PlotSection> PlotsIfPresent(const fs::path& path) {
  return fs::exists(path) ? ReadPlotsJson(path.string()) : std::vector<PlotSection>{};
}

}  // namespace

DiscoveryData LiveDiscovery(const std::string& dir) {
  DiscoveryData d;
  d.dir = dir;
  d.live = true;
  return d;
}

void AppendLiveStep(DiscoveryData* data, const LiveDiscoveryStep& step) {
  data->file.steps.push_back(step.step);
  data->live_plots.push_back(step.plots);
  if (!step.step.accepted.empty()) data->file.causes.push_back(step.step.accepted);
}

std::vector<PlotSection> StepPlotsBefore(const DiscoveryData& data, int step) {
  if (step < 0 || step >= static_cast<int>(data.file.steps.size())) return {};
  if (data.live) return step < static_cast<int>(data.live_plots.size()) ? data.live_plots[step] : std::vector<PlotSection>{};
  return PlotsIfPresent(fs::path(data.dir) / "plots" / ("step-" + std::to_string(step + 1) + ".json"));
}

std::vector<PlotSection> StepPlotsAfter(const DiscoveryData& data, int step) {
  const int n = static_cast<int>(data.file.steps.size());
  if (step < 0 || step >= n) return {};
  if (data.live)  // the next step's model, once it has been tested
    return step + 1 < static_cast<int>(data.live_plots.size()) ? data.live_plots[step + 1] : std::vector<PlotSection>{};
  const fs::path plots = fs::path(data.dir) / "plots";
  return PlotsIfPresent(step + 1 < n ? plots / ("step-" + std::to_string(step + 2) + ".json") : plots / "final.json");
}

// ---- steps ----

StepTableModel::StepTableModel(QObject* parent) : QAbstractTableModel(parent) {}

void StepTableModel::SetData(const DiscoveryData* data) {
  beginResetModel();
  data_ = data;
  endResetModel();
}

void StepTableModel::BeginAppend() {
  const int n = data_ ? static_cast<int>(data_->file.steps.size()) : 0;
  beginInsertRows({}, n, n);
}

void StepTableModel::EndAppend() { endInsertRows(); }

int StepTableModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() || !data_ ? 0 : static_cast<int>(data_->file.steps.size());
}
int StepTableModel::columnCount(const QModelIndex& parent) const { return parent.isValid() ? 0 : kColumnCount; }

QVariant StepTableModel::headerData(int section, Qt::Orientation orientation, int role) const {
  static const ColumnHeader kColumns[] = {
      {"step", "The step (from 1)."},
      {"IMU model", "The IMU model tested at this step."},
      {"effects", "Its estimated effects."},
      {"k", "Its estimated parameters."},
      {"cost", "1/2 the sum of squared whitened residuals."},
      {"BIC", "2 cost + k ln n."},
      {"accepted", "The effect accepted at this step (none: the loop stopped)."},
      {"measured \u0394cost", "Cost after the refit minus before (negative: better)."},
      {"measured \u0394BIC", "BIC after the refit minus before (negative: better)."},
      {"decision", "Why the effect was accepted, or why the loop stopped."}};
  static_assert(sizeof(kColumns) / sizeof(kColumns[0]) == kColumnCount, "a header per column");
  return HeaderOf(kColumns, section, orientation, role);
}

QVariant StepTableModel::data(const QModelIndex& index, int role) const {
  if (!data_ || !index.isValid() || index.row() >= rowCount()) return {};
  const DiscoveryFileStep& s = data_->file.steps[index.row()];
  const int c = index.column();
  if (role == Qt::UserRole) {
    switch (c) {
      case kStep: return index.row() + 1;
      case kParameters: return s.num_parameters;
      case kCost: return s.cost;
      case kBic: return s.bic;
      case kDeltaCost: return s.delta_cost;
      case kDeltaBic: return s.delta_bic;
      case kAccepted: return QString::fromStdString(s.accepted);
      default: return {};
    }
  }
  if (role == Qt::ToolTipRole && c == kDecision) return QString::fromStdString(s.decision);
  if (role != Qt::DisplayRole) return {};
  switch (c) {
    case kStep: return index.row() + 1;
    case kModel: return QString::fromStdString(s.imu_model);
    case kEffects: {
      QStringList e;
      for (const auto& x : s.effects) e << QString::fromStdString(x);
      return e.join(", ");
    }
    case kParameters: return s.num_parameters;
    case kCost: return QString::number(s.cost, 'f', 1);
    case kBic: return QString::number(s.bic, 'f', 1);
    case kAccepted: return s.accepted.empty() ? QStringLiteral("(none)") : QString::fromStdString(s.accepted);
    case kDeltaCost: return s.has_gain ? QString::number(s.delta_cost, 'f', 1) : QStringLiteral("-");
    case kDeltaBic: return s.has_gain ? QString::number(s.delta_bic, 'f', 1) : QStringLiteral("-");
    case kDecision: return QString::fromStdString(s.decision);
  }
  return {};
}

// ---- candidates ----

CandidateTableModel::CandidateTableModel(QObject* parent) : QAbstractTableModel(parent) {}

void CandidateTableModel::SetData(const DiscoveryData* data) {
  beginResetModel();
  data_ = data;
  step_ = data && !data->file.steps.empty() ? 0 : -1;
  endResetModel();
}

void CandidateTableModel::SetStep(int step) {
  beginResetModel();
  step_ = data_ && step >= 0 && step < static_cast<int>(data_->file.steps.size()) ? step : -1;
  endResetModel();
}

int CandidateTableModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() || step_ < 0 ? 0 : static_cast<int>(data_->file.steps[step_].candidates.size());
}
int CandidateTableModel::columnCount(const QModelIndex& parent) const { return parent.isValid() ? 0 : kColumnCount; }

QVariant CandidateTableModel::headerData(int section, Qt::Orientation orientation, int role) const {
  static const ColumnHeader kColumns[] = {
      {"candidate", "An effect that could be added to the step's model."},
      {"statistic", "Score statistic: chi-squared with dof degrees of freedom where the effect is absent."},
      {"dof", "Degrees of freedom: the effect's parameters."},
      {"p-value", "P(chi2_dof >= statistic)."},
      {"log10 p (Holm)", "log10 of the p-value after Holm's correction over the step's candidates."},
      {"predicted gain", "The cost decrease one Gauss-Newton step predicts (statistic / 2)."},
      {"accepted", "Whether this candidate was accepted."}};
  static_assert(sizeof(kColumns) / sizeof(kColumns[0]) == kColumnCount, "a header per column");
  return HeaderOf(kColumns, section, orientation, role);
}

QVariant CandidateTableModel::data(const QModelIndex& index, int role) const {
  if (step_ < 0 || !index.isValid() || index.row() >= rowCount()) return {};
  const DiscoveryFileStep& s = data_->file.steps[step_];
  const DiscoveryFileStep::Candidate& c = s.candidates[index.row()];
  const bool accepted = !s.accepted.empty() && c.effect == s.accepted;
  if (role == Qt::FontRole && accepted) {
    QFont bold;
    bold.setBold(true);
    return bold;
  }
  if (role == Qt::UserRole) {
    switch (index.column()) {
      case kEffect: return QString::fromStdString(c.effect);
      case kStatistic: return c.statistic;
      case kDof: return c.dof;
      case kPValue: return c.p_value;
      case kLog10PAdjusted: return c.log10_p_adjusted;
      case kPredictedGain: return c.predicted_gain;
      case kAccepted: return accepted;
    }
    return {};
  }
  if (role != Qt::DisplayRole) return {};
  switch (index.column()) {
    case kEffect: return QString::fromStdString(c.effect);
    case kStatistic: return QString::number(c.statistic, 'f', 1);
    case kDof: return c.dof;
    case kPValue: return QString::number(c.p_value, 'g', 3);
    case kLog10PAdjusted: return QString::number(c.log10_p_adjusted, 'f', 2);
    case kPredictedGain: return QString::number(c.predicted_gain, 'f', 1);
    case kAccepted: return accepted ? QStringLiteral("\u2713") : QString();
  }
  return {};
}

}  // namespace vical::ui

#include "ui/models/frames_model.h"

#include <QBrush>
#include <QColor>
#include <algorithm>
#include <filesystem>

#include "core/io/kalibr_yaml.h"
#include "core/pipeline/profile.h"
#include "core/pipeline/results_reader.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "ui/models/format.h"

namespace vical::ui {

namespace fs = std::filesystem;

FramesData LoadFrames(const std::string& dir) {
  const fs::path root(dir);
  if (!fs::exists(root / "frames.json"))
    VICAL_THROW(dir << ": no frames.json here (a results folder of vical calibrate or compare has one)");
  FramesData d;
  d.dir = dir;
  d.ledger = ReadFrameLedger(dir, /*with_corners=*/true);
  if (fs::exists(root / "profile.yaml")) d.profile_path = (root / "profile.yaml").string();
  if (fs::exists(root / "results.json")) d.dataset = ReadResultsJson((root / "results.json").string()).dataset;
  if (fs::exists(root / "camchain-imucam.yaml"))
    for (const KalibrCamera& c : ReadKalibrCamchain((root / "camchain-imucam.yaml").string(), false))
      if (c.name == d.ledger.camera) d.width = c.width, d.height = c.height;
  // The profile names the dataset absolutely; results.json as the run was given it.
  if (!d.profile_path.empty()) {
    try {
      d.dataset = LoadProfile(d.profile_path).data.path;
    } catch (const Error&) {
      // A profile that no longer loads: the frames are still shown; refitting will say why.
    }
  }
  return d;
}

std::string FrameImagePath(const FramesData& data, int64_t t_ns) {
  if (data.dataset.empty()) return {};
  const fs::path p = fs::path(data.dataset) / "mav0" / data.ledger.camera / "data" / (std::to_string(t_ns) + ".png");
  return fs::exists(p) ? p.string() : std::string();
}

std::vector<CornerResidual> FrameCorners(const FramesData& data, int64_t t_ns) {
  const auto& c = data.ledger.corners;
  auto lo = std::lower_bound(c.begin(), c.end(), t_ns, [](const CornerResidual& x, int64_t t) { return x.t_ns < t; });
  std::vector<CornerResidual> out;
  for (; lo != c.end() && lo->t_ns == t_ns; ++lo) out.push_back(*lo);
  return out;
}

FrameTableModel::FrameTableModel(QObject* parent) : QAbstractTableModel(parent) {}

void FrameTableModel::SetData(const FramesData* data) {
  beginResetModel();
  data_ = data;
  marked_.clear();
  endResetModel();
  emit MarksChanged();
}

void FrameTableModel::SetMarked(int row, bool marked) {
  if (!data_ || row < 0 || row >= rowCount()) return;
  const FrameRecord& f = data_->ledger.frames[row];
  if (!f.used && marked) return;  // only frames the fit used can be left out
  if (marked ? !marked_.insert(row).second : marked_.erase(row) == 0) return;
  emit dataChanged(index(row, 0), index(row, kColumnCount - 1));
  emit MarksChanged();
}

int FrameTableModel::MarkAbove(double rms_px) {
  if (!data_) return 0;
  int n = 0;
  for (int i = 0; i < rowCount(); ++i) {
    const FrameRecord& f = data_->ledger.frames[i];
    if (f.used && f.reprojection_px_rms > rms_px && marked_.insert(i).second) ++n;
  }
  if (n) {
    emit dataChanged(index(0, 0), index(rowCount() - 1, kColumnCount - 1));
    emit MarksChanged();
  }
  return n;
}

void FrameTableModel::ClearMarks() {
  if (marked_.empty()) return;
  marked_.clear();
  emit dataChanged(index(0, 0), index(rowCount() - 1, kColumnCount - 1));
  emit MarksChanged();
}

std::vector<int64_t> FrameTableModel::ExcludedTimestamps() const {
  std::vector<int64_t> out;
  if (!data_) return out;
  for (int i = 0; i < rowCount(); ++i) {
    const FrameRecord& f = data_->ledger.frames[i];
    if (marked_.count(i) || f.reason.rfind("excluded by the profile", 0) == 0) out.push_back(f.t_ns);
  }
  return out;
}

int FrameTableModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() || !data_ ? 0 : static_cast<int>(data_->ledger.frames.size());
}
int FrameTableModel::columnCount(const QModelIndex& parent) const { return parent.isValid() ? 0 : kColumnCount; }

QVariant FrameTableModel::headerData(int section, Qt::Orientation orientation, int role) const {
  static const ColumnHeader kColumns[] = {
      {"#", "The frame's place in the ledger."},
      {"time [s]", "Camera time from the first frame with the target."},
      {"corners", "Corners detected."},
      {"used", "Whether the fit used the frame."},
      {"reprojection RMS [px]", "RMS of its corners' reprojection errors (used frames)."},
      {"exclude", "Marked to be left out of the refit (by hand, or above the threshold)."},
      {"why not used", "Why the fit did not use it."}};
  static_assert(sizeof(kColumns) / sizeof(kColumns[0]) == kColumnCount, "a header per column");
  return HeaderOf(kColumns, section, orientation, role);
}

QVariant FrameTableModel::data(const QModelIndex& index, int role) const {
  if (!data_ || !index.isValid() || index.row() >= rowCount()) return {};
  const FrameRecord& f = data_->ledger.frames[index.row()];
  const int c = index.column();
  const double t0 = static_cast<double>(data_->ledger.frames.front().t_ns);
  if (role == Qt::CheckStateRole && c == kExclude && f.used) return marked_.count(index.row()) ? Qt::Checked : Qt::Unchecked;
  if (role == Qt::BackgroundRole) {
    if (marked_.count(index.row())) return QBrush(QColor(255, 220, 160));
    if (!f.used) return QBrush(QColor(235, 235, 235));
    return {};
  }
  if (role == Qt::UserRole) {
    switch (c) {
      case kTime: return static_cast<qlonglong>(f.t_ns);
      case kCorners: return f.corners;
      case kUsed: return f.used;
      case kReprojection: return f.reprojection_px_rms;
      case kExclude: return marked_.count(index.row()) > 0;
      case kReason: return QString::fromStdString(f.reason);
    }
    return {};
  }
  if (role == Qt::ToolTipRole && c == kReason) return QString::fromStdString(f.reason);
  if (role != Qt::DisplayRole) return {};
  switch (c) {
    case kIndex: return index.row();
    case kTime: return QString::number((static_cast<double>(f.t_ns) - t0) * 1e-9, 'f', 3);
    case kCorners: return f.corners;
    case kUsed: return f.used ? QStringLiteral("yes") : QStringLiteral("no");
    case kReprojection: return Number(f.reprojection_px_rms, 4);
    case kExclude: return {};
    case kReason: return QString::fromStdString(f.reason);
  }
  return {};
}

bool FrameTableModel::setData(const QModelIndex& index, const QVariant& value, int role) {
  if (role != Qt::CheckStateRole || index.column() != kExclude) return false;
  SetMarked(index.row(), value.toInt() == Qt::Checked);
  return true;
}

Qt::ItemFlags FrameTableModel::flags(const QModelIndex& index) const {
  Qt::ItemFlags f = QAbstractTableModel::flags(index);
  if (data_ && index.isValid() && index.column() == kExclude && data_->ledger.frames[index.row()].used) f |= Qt::ItemIsUserCheckable;
  return f;
}

void WriteExclusionProfile(const FramesData& data, const std::vector<int64_t>& timestamps, const std::string& path) {
  if (data.profile_path.empty())
    VICAL_THROW(data.dir << ": no profile.yaml (written by vical since frame ledgers exist): the run cannot be repeated");
  Profile p = LoadProfile(data.profile_path);
  if (timestamps.empty()) p.data.exclude_frames.erase(data.ledger.camera);
  else p.data.exclude_frames[data.ledger.camera] = timestamps;
  WriteFileAtomically(path, ProfileToYaml(WithAbsolutePaths(p)));
}

}  // namespace vical::ui

#include "ui/models/coverage_model.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/util/error.h"
#include "ui/models/format.h"

namespace vical::ui {

namespace fs = std::filesystem;

CoverageData LoadCoverage(const std::string& dir) {
  const fs::path json = fs::path(dir) / "coverage.json";
  if (!fs::exists(json)) VICAL_THROW(dir << ": no coverage.json here (not the output of vical detect)");
  CoverageData d;
  d.dir = dir;
  d.file = ReadCoverageJson(json.string());
  std::ifstream txt(fs::path(dir) / "coverage.txt");
  if (txt) {
    std::stringstream s;
    s << txt.rdbuf();
    d.summary = s.str();
  }
  for (const CameraCoverage& c : d.file.cameras) {
    const fs::path folder = fs::path(dir) / "overlays" / c.camera;
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) continue;
    std::vector<std::string>& images = d.overlays[c.camera];
    for (const auto& e : fs::directory_iterator(folder, ec))
      if (e.path().extension() == ".png") images.push_back(e.path().string());
    // Named by t_ns: equal-length decimal names sort in time order, others by length first.
    std::sort(images.begin(), images.end(), [](const std::string& a, const std::string& b) {
      const std::string na = fs::path(a).stem().string(), nb = fs::path(b).stem().string();
      return na.size() != nb.size() ? na.size() < nb.size() : na < nb;
    });
  }
  return d;
}

std::vector<Plot> CameraCoveragePlots(const CoverageData& data, int index) {
  if (index < 0 || index >= static_cast<int>(data.file.cameras.size())) return {};
  return CoveragePlots(data.file.cameras[index]);
}

Plot LiveCoveragePlot(const CornerHeatMap& map) {
  char caption[300];
  std::snprintf(caption, sizeof caption,
                "Detected corners per %d x %d px cell over the image (grey: none yet), filling as frames arrive: "
                "%d frames, %d with the target, %ld corners so far. Move the target into the grey parts, the "
                "borders above all (lens distortion).",
                map.cell_px, map.cell_px, map.frames, map.frames_with_target, map.corners);
  return CornerHeatMapPlot(map, caption);
}

CoverageTableModel::CoverageTableModel(QObject* parent) : QAbstractTableModel(parent) {}

void CoverageTableModel::SetData(const CoverageData* data) {
  beginResetModel();
  data_ = data;
  endResetModel();
}

int CoverageTableModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() || !data_ ? 0 : static_cast<int>(data_->file.cameras.size());
}
int CoverageTableModel::columnCount(const QModelIndex& parent) const { return parent.isValid() ? 0 : kColumnCount; }

QVariant CoverageTableModel::headerData(int section, Qt::Orientation orientation, int role) const {
  static const ColumnHeader kColumns[] = {
      {"camera", "The camera (camchain name)."},
      {"resolution", "Image width x height [px]."},
      {"frames", "Images of this camera in the recording."},
      {"with target", "Frames in which the target was detected."},
      {"with pose", "Frames with a PnP pose (for distance and view angle)."},
      {"corners", "Detected corners inside the image."},
      {"covered", "Regions of the coverage grid holding enough corners, of all."},
      {"left %", "Share of the corners in the left border band."},
      {"right %", "Share of the corners in the right border band."},
      {"top %", "Share of the corners in the top border band."},
      {"bottom %", "Share of the corners in the bottom border band."},
      {"hints", "How many recording hints the coverage gave (see the text below)."}};
  static_assert(sizeof(kColumns) / sizeof(kColumns[0]) == kColumnCount, "a header per column");
  return HeaderOf(kColumns, section, orientation, role);
}

QVariant CoverageTableModel::data(const QModelIndex& index, int role) const {
  if (!data_ || !index.isValid() || index.row() >= rowCount()) return {};
  const CameraCoverage& c = data_->file.cameras[index.row()];
  if (role == Qt::ToolTipRole && index.column() == kHints) {
    QStringList hints;
    for (const auto& h : c.hints) hints << QString::fromStdString(h);
    return hints.join("\n");
  }
  const bool text = role == Qt::DisplayRole;
  if (!text && role != Qt::UserRole) return {};
  switch (index.column()) {
    case kCamera: return QString::fromStdString(c.camera);
    case kResolution:
      return text ? QVariant(QStringLiteral("%1 x %2").arg(c.width).arg(c.height)) : QVariant(c.width);
    case kFrames: return c.frames;
    case kWithTarget: return c.frames_with_target;
    case kWithPose: return c.frames_with_pose;
    case kCorners: return static_cast<qlonglong>(c.corners);
    case kCovered:
      return text ? QVariant(QStringLiteral("%1 / %2 (%3 %)").arg(c.regions_covered).arg(c.regions).arg(Number(100 * c.covered_fraction, 3)))
                  : QVariant(c.covered_fraction);
    case kLeft:
    case kRight:
    case kTop:
    case kBottom: {
      const double share = c.border_share[index.column() - kLeft];
      return text ? QVariant(Number(100 * share, 3)) : QVariant(share);
    }
    case kHints: return static_cast<int>(c.hints.size());
  }
  return {};
}

}  // namespace vical::ui

#pragma once
// A `vical detect` output folder as the workbench shows it (no widget code): each camera's coverage
// (coverage.json) as a table, its plots (the heat map of where the corners fell, distance and view
// angle histograms: CoveragePlots, the report's own), the hints (coverage.txt) and the overlay
// images the run drew (overlays/<camera>/<t_ns>.png, with --overlays N). Also the heat map of a
// live ingest session, filling as frames arrive.
#include <QAbstractTableModel>
#include <map>
#include <string>
#include <vector>

#include "core/diagnostics/coverage.h"
#include "core/io/svg_plot.h"
#include "core/pipeline/run_files.h"

namespace vical::ui {

struct CoverageData {
  std::string dir;
  CoverageFile file;
  std::string summary;  // coverage.txt ("" where absent)
  // Per camera: its overlay images, in time order (none where the run drew none).
  std::map<std::string, std::vector<std::string>> overlays;
};

// Reads <dir>/coverage.json, coverage.txt and lists overlays/; throws vical::Error naming the file.
CoverageData LoadCoverage(const std::string& dir);

// The plots of camera `index` (CoveragePlots of the file's coverage: what report.html draws).
std::vector<Plot> CameraCoveragePlots(const CoverageData& data, int index);

// The heat map of a live session's camera, with what it counts so far in its caption.
Plot LiveCoveragePlot(const CornerHeatMap& map);

// One row per camera: resolution, frames, frames with the target and with a pose, corners, regions
// covered, the border bands' shares and the number of hints. UserRole: the number.
class CoverageTableModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  enum Column { kCamera, kResolution, kFrames, kWithTarget, kWithPose, kCorners, kCovered, kLeft, kRight, kTop, kBottom,
                kHints, kColumnCount };
  explicit CoverageTableModel(QObject* parent = nullptr);
  void SetData(const CoverageData* data);
  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  QVariant headerData(int section, Qt::Orientation orientation, int role) const override;

 private:
  const CoverageData* data_ = nullptr;
};

}  // namespace vical::ui

#pragma once
// The frames of a calibration as the workbench's frames panel shows them (no widget code): the
// ledger of every frame (time, corners, used or why not, reprojection error), marks for frames to
// exclude (by hand or above an error threshold), and the profile that refits without them.
#include <QAbstractTableModel>
#include <set>
#include <string>
#include <vector>

#include "core/pipeline/frame_ledger.h"

namespace vical::ui {

struct FramesData {
  std::string dir;           // the results folder
  FrameLedger ledger;        // with the corner residuals
  std::string profile_path;  // <dir>/profile.yaml where the run wrote it ("" otherwise)
  std::string dataset;       // the dataset folder or file of the run (results.json)
  int width = 0, height = 0; // the camera's resolution (the results' camchain; 0 where absent)
};

// Reads <dir>/frames.json, corner-residuals.csv and results.json; throws vical::Error naming the
// file where one is missing or damaged.
FramesData LoadFrames(const std::string& dir);

// The image of a frame where the dataset has one (ASL layout: mav0/<camera>/data/<t_ns>.png);
// "" otherwise.
std::string FrameImagePath(const FramesData& data, int64_t t_ns);

// The corners of one frame (measured position and residual), from the ledger.
std::vector<CornerResidual> FrameCorners(const FramesData& data, int64_t t_ns);

class FrameTableModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  enum Column { kIndex, kTime, kCorners, kUsed, kReprojection, kExclude, kReason, kColumnCount };
  explicit FrameTableModel(QObject* parent = nullptr);
  void SetData(const FramesData* data);
  // Marks a frame (row) for exclusion; only frames with the target can be.
  void SetMarked(int row, bool marked);
  // Marks every used frame whose reprojection RMS is above `rms_px`; returns how many it marked.
  int MarkAbove(double rms_px);
  void ClearMarks();
  // The frames to leave out of the refit: those the run already excluded and the marked ones, in
  // time order.
  std::vector<int64_t> ExcludedTimestamps() const;
  int MarkedCount() const { return static_cast<int>(marked_.size()); }

  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  QVariant headerData(int section, Qt::Orientation orientation, int role) const override;
  bool setData(const QModelIndex& index, const QVariant& value, int role) override;
  Qt::ItemFlags flags(const QModelIndex& index) const override;

 signals:
  void MarksChanged();

 private:
  const FramesData* data_ = nullptr;
  std::set<int> marked_;
};

// The run's profile (profile.yaml) with data.exclude_frames for the ledger's camera set to
// `timestamps`, written to `path` (YAML that `vical calibrate --profile` runs unchanged). Throws
// vical::Error where the results folder has no profile.yaml.
void WriteExclusionProfile(const FramesData& data, const std::vector<int64_t>& timestamps, const std::string& path);

}  // namespace vical::ui

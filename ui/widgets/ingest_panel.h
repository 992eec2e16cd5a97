#pragma once
// The live-ingest panel: the same session as `vical ingest` (LCM plugin) on a worker thread. Per
// channel the rate, drops by cause, lost sequence numbers and gaps; the live sigmas of T_cam_imu and
// the time offset as bars against the profile's targets, with the motion hints; each camera's
// coverage heat map (where its corners fell) filling as frames are detected; Stop and calibrate
// ends the reception and calibrates the recorded log (a new results folder).
#include <QWidget>
#include <memory>

#include "ui/models/ingest_model.h"

class QHBoxLayout;
class QLabel;
class QLineEdit;
class QListWidget;
class QPushButton;
class QTableView;

namespace vical {
class PluginRegistry;
}

namespace vical::ui {

class IngestJob;
class PlotWidget;

// Bars of the live sigmas against their targets (a tick at the target; green once below it).
class SigmaBarsWidget : public QWidget {
  Q_OBJECT
 public:
  explicit SigmaBarsWidget(QWidget* parent = nullptr);
  void SetBars(std::vector<SigmaBar> bars);
  const std::vector<SigmaBar>& Bars() const { return bars_; }
  QSize sizeHint() const override { return {600, 120}; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  std::vector<SigmaBar> bars_;
};

class IngestPanel : public QWidget {
  Q_OBJECT
 public:
  IngestPanel(PluginRegistry* registry, QWidget* parent = nullptr);
  ~IngestPanel() override;
  void SetProfile(const QString& path);
  void SetOutput(const QString& path);
  bool Start();  // false with the message in ErrorText
  // Ends the reception; with `calibrate`, CalibrateLog follows once the log is complete (at once
  // where the session already ended, e.g. with its sigma targets met).
  void Stop(bool calibrate);
  bool Running() const;
  IngestJob* Job() { return job_.get(); }
  ChannelTableModel* Channels() { return &channels_; }
  SigmaBarsWidget* Bars() { return bars_; }
  // One per camera of the rig, updated with every status.
  const std::vector<PlotWidget*>& HeatMaps() const { return heat_maps_; }
  QString ErrorText() const;
  QString StateText() const;
  static bool Available();  // whether this build has the LCM plugin

 signals:
  void CalibrateLog(QString log_path, QString profile, QString out_dir);
  void Ended();

 private:
  void ShowStatus();

  PluginRegistry* registry_;
  std::unique_ptr<IngestJob> job_;
  bool calibrate_after_ = false;
  QString last_log_;  // the last session's recording (calibrated by "Stop and calibrate" once stopped)
  ChannelTableModel channels_;
  QLineEdit *profile_, *out_;
  QPushButton *start_, *stop_, *stop_calibrate_;
  QLabel *state_, *error_;
  QTableView* table_;
  QHBoxLayout* heat_layout_;
  std::vector<PlotWidget*> heat_maps_;
  SigmaBarsWidget* bars_;
  QListWidget* hints_;
};

}  // namespace vical::ui

#pragma once
// What the live-ingest panel shows of an ingest session's status (no widget code, no LCM): the
// channels (rate, drops by cause, sequence numbers lost, gaps) and the live sigmas of T_cam_imu and
// the time offset against the profile's targets.
#include <QAbstractTableModel>
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/pipeline/profile.h"

namespace vical::ui {

class ChannelTableModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  enum Column { kChannel, kReceived, kAccepted, kRate, kOversized, kMalformed, kDuplicates, kOutOfOrder, kLost, kGaps,
                kLargestGap, kColumnCount };
  explicit ChannelTableModel(QObject* parent = nullptr);
  void SetChannels(std::vector<ChannelStats> channels);
  const std::vector<ChannelStats>& Channels() const { return channels_; }
  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role) const override;
  QVariant headerData(int section, Qt::Orientation orientation, int role) const override;

 private:
  std::vector<ChannelStats> channels_;
};

// One bar: the largest sigma of a quantity against its target (0: none).
struct SigmaBar {
  std::string label, unit;
  double value = NAN, target = 0;
  bool Met() const { return target > 0 && value <= target; }
};

// The bars of a live estimate: translation [mm] and rotation [deg] (the largest axis' sigma) and
// the time offset [ms], with the profile's ingest targets.
std::vector<SigmaBar> SigmaBars(const Eigen::Vector3d& sigma_translation_m, const Eigen::Vector3d& sigma_rotation_rad,
                                double sigma_timeshift_s, const IngestSection& targets);

}  // namespace vical::ui

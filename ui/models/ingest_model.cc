#include "ui/models/ingest_model.h"

#include <QBrush>
#include <QColor>
#include <cmath>

#include "ui/models/format.h"

namespace vical::ui {

ChannelTableModel::ChannelTableModel(QObject* parent) : QAbstractTableModel(parent) {}

void ChannelTableModel::SetChannels(std::vector<ChannelStats> channels) {
  if (channels.size() != channels_.size()) {
    beginResetModel();
    channels_ = std::move(channels);
    endResetModel();
    return;
  }
  channels_ = std::move(channels);
  if (!channels_.empty()) emit dataChanged(index(0, 0), index(rowCount() - 1, kColumnCount - 1));
}

int ChannelTableModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : static_cast<int>(channels_.size());
}
int ChannelTableModel::columnCount(const QModelIndex& parent) const { return parent.isValid() ? 0 : kColumnCount; }

QVariant ChannelTableModel::headerData(int section, Qt::Orientation orientation, int role) const {
  static const ColumnHeader kColumns[] = {
      {"channel", "The LCM channel."},
      {"received", "Messages received."},
      {"accepted", "Messages accepted into the recording."},
      {"rate [Hz]", "Accepted messages per second of their timestamps."},
      {"oversized", "Dropped: larger than ingest.max_message_mib."},
      {"malformed", "Dropped: could not be decoded."},
      {"duplicates", "Dropped: a timestamp received twice."},
      {"out of order", "Dropped: older than the channel's last."},
      {"lost", "Sequence numbers skipped (messages the network lost)."},
      {"gaps", "Time steps above 5 times the channel's usual period."},
      {"largest gap [s]", "The longest of those."}};
  static_assert(sizeof(kColumns) / sizeof(kColumns[0]) == kColumnCount, "a header per column");
  return HeaderOf(kColumns, section, orientation, role);
}

QVariant ChannelTableModel::data(const QModelIndex& index, int role) const {
  if (!index.isValid() || index.row() >= rowCount()) return {};
  const ChannelStats& c = channels_[index.row()];
  auto number = [&]() -> double {
    switch (index.column()) {
      case kReceived: return c.received;
      case kAccepted: return c.accepted;
      case kRate: return c.rate_hz();
      case kOversized: return c.oversized;
      case kMalformed: return c.malformed;
      case kDuplicates: return c.duplicates;
      case kOutOfOrder: return c.out_of_order;
      case kLost: return c.lost;
      case kGaps: return c.gaps;
      case kLargestGap: return c.largest_gap_s;
    }
    return NAN;
  };
  if (role == Qt::UserRole) return index.column() == kChannel ? QVariant(QString::fromStdString(c.channel)) : QVariant(number());
  if (role == Qt::BackgroundRole && index.column() >= kOversized && index.column() <= kGaps && number() > 0)
    return QBrush(QColor(255, 220, 160));
  if (role != Qt::DisplayRole) return {};
  if (index.column() == kChannel) return QString::fromStdString(c.channel);
  if (index.column() == kRate || index.column() == kLargestGap) return Number(number(), 4);
  return QString::number(static_cast<long long>(number()));
}

std::vector<SigmaBar> SigmaBars(const Eigen::Vector3d& sigma_translation_m, const Eigen::Vector3d& sigma_rotation_rad,
                                double sigma_timeshift_s, const IngestSection& targets) {
  return {{"T_cam_imu translation (largest axis)", "mm", 1e3 * sigma_translation_m.maxCoeff(), targets.target_sigma_translation_mm},
          {"T_cam_imu rotation (largest axis)", "deg", sigma_rotation_rad.maxCoeff() * 180 / M_PI, targets.target_sigma_rotation_deg},
          {"time offset", "ms", 1e3 * sigma_timeshift_s, targets.target_sigma_timeshift_ms}};
}

}  // namespace vical::ui

#pragma once
// Data source "lcm-log": an LCM log file (written by vical ingest, vical publish --to-log or
// lcm-logger) holding vical_lcm messages (plugins/lcm/messages/*.lcm): imu_t on the IMU channel,
// image_t or corners_t on each camera's channel, sensor_t on the channel of each sensor plugin's
// stream configured by a <prefix><n>.yaml beside imu.yaml ("mag0.yaml", see
// plugins/data_sources/sensor_streams.h). Channels are the profile's data.topics (sensor name ->
// channel), by default the sensor names ("imu0", "cam0", "mag0"). Kalibr's YAML files are read from
// beside the log unless the profile names them. Every message passes the ChannelMonitor's
// rules; what it drops is counted in Dataset::channels and warned about. Images are detected in
// one streaming pass as for the other image sources.
#include "core/data/data_source.h"
#include "core/pipeline/registry.h"

namespace vical {

class LcmLogDataSource final : public DataSource {
 public:
  explicit LcmLogDataSource(const PluginRegistry* registry) : registry_(registry) {}
  std::string name() const override { return "lcm-log"; }
  Dataset Load(const DataSourceRequest& request) const override;

 private:
  const PluginRegistry* registry_;
};

// The channel of `sensor`: request.topics, else the sensor's name.
std::string ChannelOf(const DataSourceRequest& request, const std::string& sensor);

}  // namespace vical

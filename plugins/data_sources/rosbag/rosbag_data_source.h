#pragma once
// Data source "rosbag": a ROS1 bag (read with Debian's librosbag-storage, no ROS installation
// needed) holding sensor_msgs/Imu and sensor_msgs/Image (mono8, mono16, rgb8, bgr8) or
// sensor_msgs/CompressedImage messages, and the streams of sensor plugins configured by a
// <prefix><n>.yaml beside imu.yaml ("mag0.yaml", plugins/data_sources/sensor_streams.h) in the
// message types their plugins decode (SensorModel::RosMessageTypes). Topics come from the
// profile's data.topics or the `rostopic` keys of Kalibr's imu.yaml and camchain.yaml (and of the
// sensor YAMLs; default /mag0), which are read from beside the bag unless the profile names them. Measurement times are the messages' header stamps. A time window counts
// from the bag's start, as Kalibr's --bag-from-to does. Images are decoded and detected in one
// streaming pass (see image_stream.h); nothing but the corners is kept.
#include <cstdint>
#include <string>
#include <vector>

#include "core/data/data_source.h"
#include "core/pipeline/registry.h"

namespace vical {

class RosbagDataSource final : public DataSource {
 public:
  explicit RosbagDataSource(const PluginRegistry* registry) : registry_(registry) {}
  std::string name() const override { return "rosbag"; }
  Dataset Load(const DataSourceRequest& request) const override;

 private:
  const PluginRegistry* registry_;
};

// Writes an ASL folder with images (mav0/imu0/data.csv, mav0/camN/data.csv and data/) as a ROS1 bag:
// /imu0 as sensor_msgs/Imu and /camN/image_raw as sensor_msgs/Image in `encoding` (mono8, mono16,
// rgb8, bgr8) or, for "png" or "jpeg", /camN/image_raw/compressed as sensor_msgs/CompressedImage.
// Messages are written in time order with the measurement time as both header stamp and bag time.
struct RosbagWriteOptions {
  std::string encoding = "mono8";
  void Check() const;
};
void WriteAslAsRosbag(const std::string& asl_folder, const std::string& bag_path, const RosbagWriteOptions& options,
                      const ProgressCallback& progress = {});

// Appends sensor_msgs/Image messages with the given encoding and rows, as they are, to `topic` of
// the bag at `bag_path` (created if absent). For drivers that hold raw buffers, and for tests.
struct RawImageMessage {
  int64_t t_ns = 0;
  std::string encoding;
  int width = 0, height = 0;
  size_t step = 0;
  std::vector<uint8_t> data;
};
void AppendRawImages(const std::string& bag_path, const std::string& topic, const std::vector<RawImageMessage>& images);

}  // namespace vical

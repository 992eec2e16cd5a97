// Harnesses for LCM: a log file through the lcm-log data source, and one live message as ingest
// decodes it (imu_t on the IMU's channel; corners_t or image_t on a camera's; sensor_t on a sensor
// stream's), images detected.
#include <cmath>

#include "fuzz/harness.h"
#include "fuzz/harnesses/checks.h"
#include "fuzz/harnesses/dataset_checks.h"
#include "fuzz/harnesses/registry.h"
#include "plugins/lcm/channel_monitor.h"
#include "plugins/lcm/messages.h"

namespace vical::fuzz {

void LcmLog(const uint8_t* data, size_t size) { LoadThroughSource("lcm-log", "recording.lcmlog", data, size); }

// The first byte says the channel (even: the IMU's, odd: a camera's), the rest is the message.
void LcmMessage(const uint8_t* data, size_t size) {
  if (size == 0) return;
  const bool imu_channel = data[0] % 2 == 0;
  SensorMessage m = DecodeSensorMessage(data + 1, size - 1, imu_channel, *FuzzAprilgrid(), "cam0");
  // The same bytes as a sensor plugin's sample (sensor_t) of as many fields as the first byte says.
  vical_lcm::sensor_t sample{};
  if (DecodeSensorSampleMessage(data + 1, size - 1, data[0] % 8, &sample)) {
    if (sample.values.size() != static_cast<size_t>(data[0] % 8)) Defect("a sensor_t with the wrong count was accepted");
    for (double v : sample.values)
      if (!std::isfinite(v)) Defect("a sensor_t value that is not finite was accepted");
  }
  ChannelMonitor monitor(16u << 20);
  if (m.kind == SensorMessage::Kind::kMalformed) return;
  monitor.Check(imu_channel ? "imu0" : "cam0", m.t_ns, m.seq);
  if (m.kind == SensorMessage::Kind::kCorners) {
    for (const CornerObservation& c : m.corners.corners)
      if (!FuzzAprilgrid()->HasPoint(c.point_id) || !c.uv.allFinite()) Defect("a corner outside the target was accepted");
  } else if (m.kind == SensorMessage::Kind::kImage) {
    // Detected at the image's own size, so that the detector sees every image that decodes (ingest
    // first compares the size with the camchain's).
    const auto detector = FuzzRegistry().CreateTargetDetector(FuzzAprilgrid());
    std::string problem;
    const cv::Mat decoded = DecodeImage(m.image, &problem);
    if (!problem.empty()) return;
    CheckDetection(DetectEncodedImage(m.image, *detector, decoded.cols, decoded.rows), *FuzzAprilgrid(), decoded.cols,
                   decoded.rows);
  }
}

}  // namespace vical::fuzz

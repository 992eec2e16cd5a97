#pragma once
// Replays a dataset folder (asl: IMU, images or corners.csv, sensor plugins' streams) as vical_lcm messages in time
// order: to a live LCM URL (paced at `speed` times real time), or straight into an LCM log file.
// For trying `vical ingest` without a rig, for tests, and for turning folders into logs.
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "core/pipeline/registry.h"
#include "core/util/progress.h"

namespace vical {

struct PublishOptions {
  double speed = 1.0;                     // x real time; 0: as fast as possible
  std::string image_encoding = "mono8";   // mono8 (decoded rows) or png (the files' bytes)
  std::map<std::string, std::string> topics;  // sensor name -> channel (default: the name)
  void Check() const;
};

struct PublishStats {
  long imu = 0, images = 0, corners = 0;
  long sensor_samples = 0;  // of sensor plugins' streams (mav0/<name>/sensor.yaml), as sensor_t
  double duration_s = 0;  // of the data
};

// `send(channel, t_ns, bytes, size)` delivers one encoded message. Stops early when *stop is set.
using MessageSink = std::function<void(const std::string& channel, int64_t t_ns, const void* data, int size)>;
// `registry` creates the target (to check corners.csv ids).
PublishStats PublishAslFolder(const std::string& folder, const PluginRegistry& registry, const PublishOptions& options,
                              const MessageSink& send, const std::atomic<bool>* stop = nullptr,
                              const ProgressCallback& progress = {});

}  // namespace vical

#include "plugins/lcm/publish.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <thread>

#include "core/io/image_codec.h"
#include "core/io/kalibr_yaml.h"
#include "core/util/error.h"
#include "plugins/data_sources/asl/asl_data_source.h"
#include "vical_lcm/corners_t.hpp"
#include "vical_lcm/image_t.hpp"
#include "vical_lcm/imu_t.hpp"
#include "vical_lcm/sensor_t.hpp"

namespace vical {
namespace fs = std::filesystem;

void PublishOptions::Check() const {
  if (speed < 0) VICAL_THROW("publish: speed " << speed << " is negative (0: as fast as possible)");
  if (image_encoding != "mono8" && image_encoding != "png")
    VICAL_THROW("publish: image encoding '" << image_encoding << "' is not known (known: mono8, png)");
}

namespace {

std::string Channel(const PublishOptions& o, const std::string& sensor) {
  const auto it = o.topics.find(sensor);
  return it == o.topics.end() ? sensor : it->second;
}

template <typename Message>
void Send(const MessageSink& send, const std::string& channel, const Message& m) {
  std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
  m.encode(buf.data(), 0, static_cast<int>(buf.size()));
  send(channel, m.t_ns, buf.data(), static_cast<int>(buf.size()));
}

}  // namespace

PublishStats PublishAslFolder(const std::string& folder, const PluginRegistry& registry, const PublishOptions& options,
                              const MessageSink& send, const std::atomic<bool>* stop, const ProgressCallback& progress) {
  options.Check();
  const fs::path root(folder);
  const auto imu = ReadAslImuCsv((root / "mav0" / "imu0" / "data.csv").string());
  const auto cameras = ReadKalibrCamchain((root / "camchain.yaml").string());
  const TargetPtr target = registry.CreateTarget(ReadKalibrTarget((root / "target.yaml").string()));
  // Per camera: images listed in data.csv, or the frames of corners.csv.
  struct Camera {
    std::string name, channel;
    std::vector<AslImage> images;
    std::vector<CameraFrame> corners;
  };
  std::vector<Camera> cams;
  for (const auto& kc : cameras) {
    Camera c{kc.name, Channel(options, kc.name), {}, {}};
    const fs::path dir = root / "mav0" / kc.name;
    if (fs::exists(dir / "corners.csv")) {
      c.corners = ReadAslCameraFrames((dir / "data.csv").string(), (dir / "corners.csv").string(), *target);
    } else {
      c.images = ReadAslImageList((dir / "data.csv").string());
    }
    cams.push_back(std::move(c));
  }
  // The streams of sensor plugins (mav0/<name>/sensor.yaml of a registered sensor_type).
  const std::vector<SensorStream> sensors =
      ReadAslSensorStreams((root / "mav0").string(), registry, TimeWindow(), INT64_MAX, {});
  struct Item {
    int64_t t_ns;
    int camera;  // -1: IMU; <= -2: sensor stream -2 - camera
    size_t index;
  };
  std::vector<Item> items;
  for (size_t i = 0; i < imu.size(); ++i) items.push_back({imu[i].t_ns, -1, i});
  for (size_t k = 0; k < sensors.size(); ++k)
    for (size_t i = 0; i < sensors[k].samples.size(); ++i)
      items.push_back({sensors[k].samples[i].t_ns, -2 - static_cast<int>(k), i});
  for (size_t c = 0; c < cams.size(); ++c) {
    const size_t n = cams[c].corners.empty() ? cams[c].images.size() : cams[c].corners.size();
    for (size_t i = 0; i < n; ++i)
      items.push_back({cams[c].corners.empty() ? cams[c].images[i].t_ns : cams[c].corners[i].t_ns, static_cast<int>(c), i});
  }
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.t_ns < b.t_ns; });
  PublishStats stats;
  if (items.empty()) return stats;
  const std::string imu_channel = Channel(options, "imu0");
  const auto start = std::chrono::steady_clock::now();
  const int64_t t_first = items.front().t_ns;
  for (size_t k = 0; k < items.size(); ++k) {
    if (stop && *stop) break;
    const Item& item = items[k];
    if (options.speed > 0)
      std::this_thread::sleep_until(start + std::chrono::nanoseconds(static_cast<int64_t>((item.t_ns - t_first) / options.speed)));
    if (item.camera <= -2) {
      const SensorStream& stream = sensors[static_cast<size_t>(-2 - item.camera)];
      const SensorSample& s = stream.samples[item.index];
      vical_lcm::sensor_t m{};
      m.t_ns = s.t_ns;
      m.seq = static_cast<int64_t>(item.index);
      m.count = static_cast<int32_t>(s.values.size());
      m.values = s.values;
      Send(send, Channel(options, stream.name), m);
      ++stats.sensor_samples;
    } else if (item.camera < 0) {
      const ImuSample& s = imu[item.index];
      vical_lcm::imu_t m{};
      m.t_ns = s.t_ns;
      m.seq = static_cast<int64_t>(item.index);
      for (int i = 0; i < 3; ++i) m.angular_velocity[i] = s.gyro[i], m.specific_force[i] = s.accel[i];
      Send(send, imu_channel, m);
      ++stats.imu;
    } else if (!cams[item.camera].corners.empty()) {
      const CameraFrame& f = cams[item.camera].corners[item.index];
      vical_lcm::corners_t m{};
      m.t_ns = f.t_ns;
      m.seq = static_cast<int64_t>(item.index);
      m.count = static_cast<int32_t>(f.corners.size());
      for (const auto& c : f.corners) {
        m.point_id.push_back(c.point_id);
        m.u.push_back(c.uv.x());
        m.v.push_back(c.uv.y());
      }
      Send(send, cams[item.camera].channel, m);
      ++stats.corners;
    } else {
      const Camera& cam = cams[item.camera];
      const std::string file = (root / "mav0" / cam.name / "data" / cam.images[item.index].file).string();
      vical_lcm::image_t m{};
      m.t_ns = cam.images[item.index].t_ns;
      m.seq = static_cast<int64_t>(item.index);
      if (options.image_encoding == "png") {
        std::ifstream in(file, std::ios::binary);
        if (!in) VICAL_THROW(file << ": cannot be read");
        m.data.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
        m.encoding = "png";
        const cv::Mat header = ReadImageFileOrThrow(file);
        m.width = header.cols;
        m.height = header.rows;
        m.row_stride = 0;
      } else {
        const cv::Mat grey = ReadImageFileOrThrow(file, ImageMode::kGrey8);
        m.encoding = "mono8";
        m.width = grey.cols;
        m.height = grey.rows;
        m.row_stride = grey.cols;
        m.data.resize(static_cast<size_t>(grey.cols) * grey.rows);
        for (int r = 0; r < grey.rows; ++r) std::copy(grey.ptr(r), grey.ptr(r) + grey.cols, &m.data[r * grey.cols]);
      }
      m.size = static_cast<int32_t>(m.data.size());
      Send(send, cam.channel, m);
      ++stats.images;
    }
    if (progress && k % 500 == 0) progress({"publish", double(k) / items.size(), ""});
  }
  stats.duration_s = (items.back().t_ns - t_first) * 1e-9;
  if (progress) progress({"publish", 1.0, ""});
  return stats;
}

}  // namespace vical

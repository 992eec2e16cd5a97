#include "plugins/lcm/lcm_log_source.h"
#include "plugins/lcm/log_reader.h"

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <set>

#include "core/data/clock_runs.h"
#include "core/util/error.h"
#include "core/util/time.h"
#include "plugins/data_sources/detection_cache.h"
#include "plugins/data_sources/image_stream.h"
#include "plugins/data_sources/kalibr_rig.h"
#include "plugins/data_sources/sensor_streams.h"
#include "plugins/lcm/channel_monitor.h"
#include "plugins/lcm/messages.h"

namespace vical {
namespace fs = std::filesystem;

std::string ChannelOf(const DataSourceRequest& request, const std::string& sensor) {
  const auto it = request.topics.find(sensor);
  return it == request.topics.end() ? sensor : it->second;
}

namespace {

std::unique_ptr<LcmLogReader> OpenLog(const std::string& path, size_t max_message_bytes) {
  return std::make_unique<LcmLogReader>(path, max_message_bytes);
}

}  // namespace

Dataset LcmLogDataSource::Load(const DataSourceRequest& request) const {
  if (!request.more_imus.empty())
    VICAL_THROW(request.path << ": the " << this->name() << " source reads one IMU; a rig's further IMUs ('"
                             << request.more_imus.front() << "', ...) are read from ASL folders (mav0/<name>/data.csv)");
  if (!fs::is_regular_file(request.path)) VICAL_THROW(request.path << ": not an LCM log file");
  request.window.Check();
  if (request.cameras_only)
    VICAL_THROW(request.path << ": the LCM log source reads camera-IMU recordings only; for a camera calibration "
                                "use an ASL or Kalibr folder, or a bag");
  const fs::path dir = fs::path(request.path).parent_path();
  const KalibrRig rig = ReadKalibrRig(request, dir.empty() ? fs::path(".") : dir, *registry_);
  Dataset d;
  d.source = request.path;
  d.imu.noise = rig.imu.noise;
  d.target = rig.target;
  const std::string imu_channel = ChannelOf(request, d.imu.name);
  std::map<std::string, size_t> camera_of_channel;
  for (size_t c = 0; c < rig.cameras.size(); ++c) camera_of_channel[ChannelOf(request, rig.cameras[c].name)] = c;
  // Streams of sensor plugins: <prefix><n>.yaml beside imu.yaml, each on its channel as sensor_t.
  d.sensors = SensorStreamsBeside(fs::path(rig.imu_path).parent_path().string(), *registry_, request.warn);
  std::map<std::string, size_t> sensor_of_channel;
  for (size_t k = 0; k < d.sensors.size(); ++k) sensor_of_channel[ChannelOf(request, d.sensors[k].name)] = k;

  // Pass 1: the IMU, corners sent by the publisher, and every channel's accounting. Image pixels
  // are only sized here; they are decoded in the detection pass below. Every decodable message is
  // listed per channel in arrival order first: where the clock jumped back, one part of every
  // stream is kept (core/data/clock_runs.h), and only that part is accounted and used.
  ChannelMonitor monitor(request.max_message_bytes);
  struct Arrival {
    int64_t t_ns, seq;
    SensorMessage::Kind kind;
    size_t item;  // index into imu_all, corners_all[camera] or sensor_all[stream]; images: unused
  };
  std::map<std::string, std::vector<Arrival>> arrivals;
  std::vector<ImuSample> imu_all;
  std::vector<std::vector<CameraFrame>> corners_all(rig.cameras.size());
  std::vector<std::vector<SensorSample>> sensor_all(d.sensors.size());
  std::set<std::string> other_channels;
  {
    auto log = OpenLog(request.path, request.max_message_bytes);
    while (const LcmLogEvent* ev = log->Next()) {
      const std::string& ch = ev->channel;
      const auto cam = camera_of_channel.find(ch);
      const auto sensor = sensor_of_channel.find(ch);
      if (ch != imu_channel && cam == camera_of_channel.end() && sensor == sensor_of_channel.end()) {
        other_channels.insert(ch);
        continue;
      }
      if (monitor.CheckSize(ch, ev->size) != ChannelMonitor::Verdict::kAccept) continue;
      if (sensor != sensor_of_channel.end()) {
        vical_lcm::sensor_t m{};
        if (!DecodeSensorSampleMessage(ev->data.data(), ev->size, d.sensors[sensor->second].fields.size(), &m)) {
          monitor.Malformed(ch);
          continue;
        }
        auto& all = sensor_all[sensor->second];
        arrivals[ch].push_back({m.t_ns, m.seq, SensorMessage::Kind::kSensorSample, all.size()});
        all.push_back(ToSensorSample(m));
        continue;
      }
      SensorMessage m = DecodeSensorMessage(ev->data.data(), ev->size, ch == imu_channel, *d.target, ch);
      if (m.kind == SensorMessage::Kind::kMalformed) {
        monitor.Malformed(ch);
        continue;
      }
      Arrival a{m.t_ns, m.seq, m.kind, 0};
      if (m.kind == SensorMessage::Kind::kImu) {
        a.item = imu_all.size();
        imu_all.push_back(m.imu);
      } else if (m.kind == SensorMessage::Kind::kCorners) {
        a.item = corners_all[cam->second].size();
        corners_all[cam->second].push_back(std::move(m.corners));
      }
      arrivals[ch].push_back(a);
    }
  }
  // The part of each channel kept: [begin, end) of its arrivals.
  std::vector<std::string> camera_channels;
  for (const KalibrCamera& kc : rig.cameras) camera_channels.push_back(ChannelOf(request, kc.name));
  auto runs_of = [&](const std::string& ch) {
    std::vector<int64_t> t;
    for (const Arrival& a : arrivals[ch]) t.push_back(a.t_ns);
    return SplitMessageStream(t, request.path + ": channel '" + ch + "'");
  };
  std::map<std::string, std::pair<size_t, size_t>> kept;
  for (const auto& [ch, list] : arrivals) kept[ch] = {0, list.size()};
  const std::vector<ClockRun> imu_runs = runs_of(imu_channel);
  std::vector<std::vector<ClockRun>> camera_runs;
  bool stepped = imu_runs.size() > 1;
  for (const std::string& ch : camera_channels) {
    camera_runs.push_back(runs_of(ch));
    stepped = stepped || camera_runs.back().size() > 1;
  }
  if (stepped && !imu_runs.empty()) {
    std::vector<std::string> where;
    std::vector<int64_t> shift;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      where.push_back(request.path + " channel " + camera_channels[c]);
      shift.push_back(SecondsToNs(rig.cameras[c].timeshift_cam_imu.value_or(0.0)));
    }
    const ClockRunChoice choice =
        ChooseClockRuns(imu_runs, request.path + " channel " + imu_channel, camera_runs, where, shift);
    kept[imu_channel] = {imu_runs[choice.imu].begin, imu_runs[choice.imu].end};
    for (size_t c = 0; c < rig.cameras.size(); ++c)
      if (!camera_runs[c].empty())
        kept[camera_channels[c]] = {camera_runs[c][choice.cameras[c]].begin, camera_runs[c][choice.cameras[c]].end};
    for (const auto& n : choice.notes) {
      d.notes.push_back(n);
      if (request.warn) request.warn(n);
    }
  }
  // The kept parts through the channel rules (duplicates, out of order, gaps), in arrival order.
  std::vector<std::vector<CameraFrame>> published_corners(rig.cameras.size());
  std::vector<long> images_on(rig.cameras.size(), 0);
  for (const auto& [ch, list] : arrivals) {
    const auto cam = camera_of_channel.find(ch);
    for (size_t k = kept[ch].first; k < kept[ch].second; ++k) {
      const Arrival& a = list[k];
      if (monitor.Check(ch, a.t_ns, a.seq) != ChannelMonitor::Verdict::kAccept) continue;
      if (a.kind == SensorMessage::Kind::kImu) d.imu.samples.push_back(imu_all[a.item]);
      else if (a.kind == SensorMessage::Kind::kSensorSample) {
        const size_t k = sensor_of_channel.at(ch);
        d.sensors[k].samples.push_back(std::move(sensor_all[k][a.item]));
      }
      else if (a.kind == SensorMessage::Kind::kCorners)
        published_corners[cam->second].push_back(std::move(corners_all[cam->second][a.item]));
      else ++images_on[cam->second];
    }
  }
  if (d.imu.samples.empty())
    VICAL_THROW(request.path << ": no IMU messages (vical_lcm.imu_t) on channel '" << imu_channel << "'"
                             << (other_channels.empty() ? "" : "; the log has channels " + [&] {
                                  std::string s;
                                  for (const auto& c : other_channels) s += (s.empty() ? "" : ", ") + c;
                                  return s;
                                }()));
  const int64_t t0 = d.imu.samples.front().t_ns;
  KeepWindow(request.window, &d.imu.samples);
  for (SensorStream& s : d.sensors) {
    if (s.samples.empty())
      VICAL_THROW(request.path << ": no messages (vical_lcm.sensor_t, " << s.fields.size() << " value(s) each) on channel '"
                               << ChannelOf(request, s.name) << "' of sensor stream '" << s.name << "'");
    KeepSensorWindow(request.window, t0, &s.samples);
  }

  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const KalibrCamera& kc = rig.cameras[c];
    CameraStream cam = MakeCameraStream(rig, kc, *registry_);
    const std::string ch = ChannelOf(request, kc.name);
    if (!published_corners[c].empty()) {
      cam.frames = std::move(published_corners[c]);
      KeepWindow(request.window, t0, &cam.frames);
    } else if (images_on[c] > 0) {
      // Pass 2 per camera: the accepted images, decoded and detected as they are read. A fresh
      // monitor applies the same rules, so exactly the messages accepted above are detected.
      auto log = std::shared_ptr<LcmLogReader>(OpenLog(request.path, request.max_message_bytes));
      auto replay = std::make_shared<ChannelMonitor>(request.max_message_bytes);
      auto count = std::make_shared<long>(0);
      auto arrival = std::make_shared<size_t>(0);  // decodable messages on the channel so far
      const std::pair<size_t, size_t> part = kept[ch];
      const TimeWindow window = request.window;
      const ImageProducer next = [log, replay, count, arrival, part, ch, t0, window](EncodedImage* out) {
        while (const LcmLogEvent* ev = log->Next()) {
          if (ev->channel != ch) continue;
          if (replay->CheckSize(ch, ev->size) != ChannelMonitor::Verdict::kAccept) continue;
          vical_lcm::image_t m{};
          if (!DecodeImageMessage(ev->data.data(), ev->size, &m)) continue;
          const size_t k = (*arrival)++;
          if (k < part.first || k >= part.second) continue;  // the part of a jumped clock not kept
          if (replay->Check(ch, m.t_ns, m.seq) != ChannelMonitor::Verdict::kAccept) continue;
          if (!window.Contains(m.t_ns, t0)) continue;
          *out = ToEncodedImage(std::move(m), ch + ", image " + std::to_string(++*count));
          return true;
        }
        return false;
      };
      const auto detector = registry_->CreateTargetDetector(d.target);
      const DetectionKey key{FileSignature(request.path) + " " + ch, d.target->Describe(), detector->Describe(),
                             WindowText(request.window)};
      DetectionStats stats;
      cam.frames = DetectCameraImages(request, kc.name, key, next, static_cast<size_t>(images_on[c]), *detector,
                                      *d.target, kc.width, kc.height, request.path + " channel " + ch, &stats);
      cam.detection = stats;
    } else if (request.warn) {
      request.warn(request.path + ": no images or corners on channel '" + ch + "' for camera '" + kc.name + "'");
    }
    d.cameras.push_back(std::move(cam));
  }
  for (const auto& [name, s] : monitor.stats()) d.channels.push_back(s);
  if (request.warn) {
    for (const auto& p : monitor.Problems()) request.warn(request.path + ": " + p);
    if (!other_channels.empty()) {
      std::string s;
      for (const auto& c : other_channels) s += (s.empty() ? "" : ", ") + c;
      request.warn(request.path + ": channels not used (not named in data.topics): " + s);
    }
  }
  return d;
}

}  // namespace vical

#include "plugins/lcm/ingest.h"

#include <lcm/lcm-cpp.hpp>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <mutex>
#include <thread>

#include "core/pipeline/controller.h"
#include "core/util/error.h"
#include "plugins/data_sources/image_stream.h"
#include "plugins/data_sources/kalibr_rig.h"
#include "plugins/lcm/channel_monitor.h"
#include "plugins/lcm/lcm_log_source.h"
#include "plugins/lcm/messages.h"

namespace vical {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct IngestSession::State {
  std::atomic<bool> listening{false};
  Profile profile;
  const PluginRegistry* registry = nullptr;
  std::string out_dir, log_path;
  KalibrRig rig;
  std::string imu_channel;
  std::map<std::string, size_t> camera_of_channel;
  std::vector<std::unique_ptr<TargetDetector>> detectors;

  // Receiver side, guarded by receive_mutex (Status() reads it from another thread).
  mutable std::mutex receive_mutex;
  std::unique_ptr<lcm::LogFile> log;
  int64_t event_number = 0;
  double logged_bytes = 0;
  Clock::time_point last_sync = Clock::now();
  ChannelMonitor monitor;

  // Live data, guarded by data_mutex.
  mutable std::mutex data_mutex;
  std::vector<ImuSample> imu;
  std::vector<std::vector<CameraFrame>> frames;  // per camera, in completion order
  std::vector<CornerHeatMap> coverage;           // per camera: where its corners fell so far
  long images_detected = 0, frames_with_target = 0, not_detected_live = 0, images_unusable = 0;
  std::string last_image_problem;
  std::optional<LiveEstimate> latest;
  std::vector<LiveEstimate> estimates;

  // Detection queue.
  std::mutex queue_mutex;
  std::condition_variable queue_cv;
  std::deque<std::pair<size_t, EncodedImage>> queue;
  size_t queue_bytes = 0;
  // Images waiting for detection, at most this many bytes: enough to ride out a live estimate
  // (a few seconds of two cameras) without holding a recording in memory.
  size_t queue_capacity_bytes = 64u << 20;
  bool stopping = false;

  Clock::time_point start = Clock::now();

  State() : monitor(16u << 20) {}
};

namespace {

std::string Required(const std::string& path, const char* key) {
  if (path.empty()) VICAL_THROW("ingest needs the rig's Kalibr YAML files: set data." << key << " in the profile");
  return path;
}

// Receives every message: size check, log, decode, accounting, live data. Lock order everywhere:
// receive_mutex, then queue_mutex, then data_mutex.
void OnMessage(const lcm::ReceiveBuffer* rbuf, const std::string& channel, IngestSession::State* s) {
  std::lock_guard<std::mutex> receive_lock(s->receive_mutex);
  if (s->monitor.CheckSize(channel, rbuf->data_size) != ChannelMonitor::Verdict::kAccept) return;
  lcm::LogEvent ev;
  ev.eventnum = s->event_number++;
  ev.timestamp = rbuf->recv_utime;
  ev.channel = channel;
  ev.datalen = static_cast<int32_t>(rbuf->data_size);
  ev.data = rbuf->data;
  s->log->writeEvent(&ev);
  // Flushed as written: a killed process loses nothing already received. fsync (for power loss)
  // at most every sync_every_s.
  std::fflush(s->log->getFilePtr());
  s->logged_bytes += rbuf->data_size;
  const auto now = Clock::now();
  if (std::chrono::duration<double>(now - s->last_sync).count() >= s->profile.ingest.sync_every_s) {
    fsync(fileno(s->log->getFilePtr()));
    s->last_sync = now;
  }
  const bool imu_channel = channel == s->imu_channel;
  const auto cam = s->camera_of_channel.find(channel);
  if (!imu_channel && cam == s->camera_of_channel.end()) return;  // logged, not used
  SensorMessage m = DecodeSensorMessage(rbuf->data, rbuf->data_size, imu_channel, *s->rig.target, channel);
  if (m.kind == SensorMessage::Kind::kMalformed) {
    s->monitor.Malformed(channel);
    return;
  }
  if (s->monitor.Check(channel, m.t_ns, m.seq) != ChannelMonitor::Verdict::kAccept) return;
  if (m.kind == SensorMessage::Kind::kImu) {
    std::lock_guard<std::mutex> lock(s->data_mutex);
    s->imu.push_back(m.imu);
  } else if (m.kind == SensorMessage::Kind::kCorners) {
    std::lock_guard<std::mutex> lock(s->data_mutex);
    s->frames_with_target += m.corners.corners.empty() ? 0 : 1;
    s->coverage[cam->second].Add(m.corners);
    s->frames[cam->second].push_back(std::move(m.corners));
  } else {
    std::lock_guard<std::mutex> lock(s->queue_mutex);
    if (s->queue_bytes + m.image.bytes.size() > s->queue_capacity_bytes) {
      std::lock_guard<std::mutex> data_lock(s->data_mutex);
      ++s->not_detected_live;
      return;
    }
    s->queue_bytes += m.image.bytes.size();
    s->queue.emplace_back(cam->second, std::move(m.image));
    s->queue_cv.notify_one();
  }
}

void DetectionWorker(IngestSession::State* s) {
  while (true) {
    std::pair<size_t, EncodedImage> item;
    {
      std::unique_lock<std::mutex> lock(s->queue_mutex);
      s->queue_cv.wait(lock, [&] { return s->stopping || !s->queue.empty(); });
      if (s->queue.empty()) return;  // stopping and drained
      item = std::move(s->queue.front());
      s->queue.pop_front();
      s->queue_bytes -= item.second.bytes.size();
    }
    const KalibrCamera& kc = s->rig.cameras[item.first];
    ImageDetection r = DetectEncodedImage(item.second, *s->detectors[item.first], kc.width, kc.height);
    const bool used = r.problem.empty();
    CameraFrame f = std::move(r.frame);
    std::lock_guard<std::mutex> lock(s->data_mutex);
    if (used) ++s->images_detected;
    if (!used) {
      ++s->images_unusable;
      s->last_image_problem = item.second.label + ": " + r.problem;
    }
    s->frames_with_target += f.corners.empty() ? 0 : 1;
    s->coverage[item.first].Add(f);
    s->frames[item.first].push_back(std::move(f));
  }
}

}  // namespace

IngestSession::IngestSession(const Profile& profile, const PluginRegistry& registry, const std::string& out_dir)
    : s_(std::make_unique<State>()) {
  profile.ingest.Check();
  s_->profile = profile;
  s_->registry = &registry;
  s_->out_dir = out_dir;
  s_->monitor = ChannelMonitor(static_cast<size_t>(profile.ingest.max_message_mib * 1024 * 1024));
  DataSourceRequest req;
  req.camchain_yaml = Required(profile.data.camchain, "camchain");
  req.imu_yaml = Required(profile.data.imu, "imu");
  req.target_yaml = Required(profile.data.target, "target");
  s_->rig = ReadKalibrRig(req, ".", registry);
  req.topics = profile.data.topics;
  s_->imu_channel = ChannelOf(req, "imu0");
  for (size_t c = 0; c < s_->rig.cameras.size(); ++c) {
    s_->camera_of_channel[ChannelOf(req, s_->rig.cameras[c].name)] = c;
    s_->detectors.push_back(registry.CreateTargetDetector(s_->rig.target));
  }
  s_->frames.resize(s_->rig.cameras.size());
  for (const KalibrCamera& kc : s_->rig.cameras) s_->coverage.emplace_back(kc.name, kc.width, kc.height, CoverageOptions().heat_cell_px);
  fs::create_directories(out_dir);
  // Beside the log, the YAML files make the folder a complete recording (source lcm-log).
  fs::copy_file(s_->rig.camchain_path, fs::path(out_dir) / "camchain.yaml", fs::copy_options::overwrite_existing);
  fs::copy_file(s_->rig.imu_path, fs::path(out_dir) / "imu.yaml", fs::copy_options::overwrite_existing);
  fs::copy_file(s_->rig.target_path, fs::path(out_dir) / "target.yaml", fs::copy_options::overwrite_existing);
  s_->log_path = (fs::path(out_dir) / "recording.lcmlog").string();
  s_->log = std::make_unique<lcm::LogFile>(s_->log_path, "w");
  if (!s_->log->good()) VICAL_THROW(s_->log_path << ": cannot be written");
}

IngestSession::~IngestSession() = default;

const std::string& IngestSession::log_path() const { return s_->log_path; }

bool IngestSession::Listening() const { return s_->listening; }

IngestStatus IngestSession::Status() const {
  IngestStatus st;
  st.elapsed_s = std::chrono::duration<double>(Clock::now() - s_->start).count();
  std::lock_guard<std::mutex> receive_lock(s_->receive_mutex);
  for (const auto& [name, c] : s_->monitor.stats()) st.channels.push_back(c);
  st.logged_messages = s_->event_number;
  st.logged_mib = s_->logged_bytes / (1024.0 * 1024.0);
  std::lock_guard<std::mutex> lock(s_->data_mutex);
  st.images_detected = s_->images_detected;
  st.frames_with_target = s_->frames_with_target;
  st.images_not_detected_live = s_->not_detected_live;
  st.images_unusable = s_->images_unusable;
  st.last_image_problem = s_->last_image_problem;
  st.estimate = s_->latest;
  st.coverage = s_->coverage;
  return st;
}

LiveEstimate IngestSession::EstimateNow() {
  LiveEstimate e;
  const auto t0 = Clock::now();
  Dataset d;
  d.source = s_->log_path + " (live)";
  d.imu.noise = s_->rig.imu.noise;
  d.target = s_->rig.target;
  {
    std::lock_guard<std::mutex> lock(s_->data_mutex);
    d.imu.samples = s_->imu;
    for (size_t c = 0; c < s_->rig.cameras.size(); ++c) {
      CameraStream cam = MakeCameraStream(s_->rig, s_->rig.cameras[c], *s_->registry);
      cam.frames = s_->frames[c];
      d.cameras.push_back(std::move(cam));
    }
  }
  for (auto& cam : d.cameras) {
    std::sort(cam.frames.begin(), cam.frames.end(), [](const CameraFrame& a, const CameraFrame& b) { return a.t_ns < b.t_ns; });
    cam.frames.erase(std::unique(cam.frames.begin(), cam.frames.end(),
                                 [](const CameraFrame& a, const CameraFrame& b) { return a.t_ns == b.t_ns; }),
                     cam.frames.end());
  }
  e.data_s = d.imu.samples.size() > 1 ? (d.imu.samples.back().t_ns - d.imu.samples.front().t_ns) * 1e-9 : 0;
  for (const auto& cam : d.cameras)
    if (cam.name == s_->profile.data.camera)
      e.frames = static_cast<int>(std::count_if(cam.frames.begin(), cam.frames.end(), [](const CameraFrame& f) { return !f.corners.empty(); }));
  if (e.data_s < s_->profile.ingest.min_data_s) {
    e.message = "waiting for " + std::to_string(static_cast<int>(s_->profile.ingest.min_data_s)) + " s of IMU data";
    return e;
  }
  // The profile's model and spline settings; fewer iterations (the fit starts from data each time).
  Profile quick = s_->profile;
  quick.solver.max_iterations = std::min(quick.solver.max_iterations, 20);
  quick.solver.verbose = false;
  try {
    const CalibrationReport r = CalibrateDataset(d, quick, *s_->registry, {});
    e.ok = r.covariance_ok;
    e.message = r.covariance_ok ? "" : r.covariance_message;
    e.sigma_translation_m = r.sigma_translation_m;
    e.sigma_rotation_rad = r.sigma_rotation_rad;
    e.sigma_timeshift_s = r.sigma_timeshift_s;
  } catch (const std::exception& ex) {
    e.message = ex.what();
  }
  e.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const IngestSection& g = s_->profile.ingest;
  const bool any_target = g.target_sigma_translation_mm > 0 || g.target_sigma_rotation_deg > 0 || g.target_sigma_timeshift_ms > 0;
  if (e.ok && any_target) {
    e.targets_met = (g.target_sigma_translation_mm <= 0 || e.sigma_translation_m.maxCoeff() * 1e3 <= g.target_sigma_translation_mm) &&
                    (g.target_sigma_rotation_deg <= 0 || e.sigma_rotation_rad.maxCoeff() * 180 / M_PI <= g.target_sigma_rotation_deg) &&
                    (g.target_sigma_timeshift_ms <= 0 || !s_->profile.model.time_offset ||
                     e.sigma_timeshift_s * 1e3 <= g.target_sigma_timeshift_ms);
  }
  e.hints = MotionHints(e, g);
  std::lock_guard<std::mutex> lock(s_->data_mutex);
  s_->latest = e;
  s_->estimates.push_back(e);
  return e;
}

IngestResult IngestSession::Run(lcm::LCM* lcm, const std::atomic<bool>* stop,
                                const std::function<void(const IngestStatus&)>& on_status) {
  if (!lcm || !lcm->good()) VICAL_THROW("ingest: the LCM instance is not usable (" << s_->profile.ingest.url << ")");
  State* s = s_.get();
  s->start = Clock::now();
  lcm::Subscription* sub = lcm->subscribeFunction(".*", &OnMessage, s);
  sub->setQueueCapacity(1000);  // a burst of IMU messages must not overflow the subscription
  s->listening = true;
  std::atomic<bool> done{false};
  std::thread receiver([&] {
    while (!done) lcm->handleTimeout(50);
  });
  // One detection worker per core: the receiver and the estimator are mostly idle.
  const int n_workers = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::thread> workers;
  for (int k = 0; k < n_workers; ++k) workers.emplace_back(DetectionWorker, s);
  std::atomic<bool> estimate_met{false};
  std::thread estimator([&] {
    // Below the receiver and the detection workers: a live estimate may take a few seconds of CPU
    // and must not starve them.
    setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10);
    auto next = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s->profile.ingest.estimate_every_s));
    while (!done) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (Clock::now() < next) continue;
      const LiveEstimate e = EstimateNow();
      if (e.targets_met) estimate_met = true;
      next = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s->profile.ingest.estimate_every_s));
    }
  });
  IngestResult result;
  auto last_status = Clock::now();
  while (true) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const double elapsed = std::chrono::duration<double>(Clock::now() - s->start).count();
    if (stop && *stop) result.stop_reason = "interrupted";
    else if (s->profile.ingest.duration_s > 0 && elapsed >= s->profile.ingest.duration_s) result.stop_reason = "duration";
    else if (estimate_met) result.stop_reason = "sigma targets met";
    if (on_status && (Clock::now() - last_status > std::chrono::seconds(1) || !result.stop_reason.empty())) {
      on_status(Status());
      last_status = Clock::now();
    }
    if (!result.stop_reason.empty()) break;
  }
  done = true;
  receiver.join();
  lcm->unsubscribe(sub);
  s->listening = false;
  estimator.join();
  {
    std::lock_guard<std::mutex> lock(s->queue_mutex);
    s->stopping = true;
  }
  s->queue_cv.notify_all();
  for (auto& w : workers) w.join();
  {
    std::lock_guard<std::mutex> receive_lock(s->receive_mutex);
    std::fflush(s->log->getFilePtr());
    fsync(fileno(s->log->getFilePtr()));
    s->log.reset();  // closes the file
  }
  result.log_path = s->log_path;
  result.status = Status();
  std::lock_guard<std::mutex> lock(s->data_mutex);
  result.estimates = s->estimates;
  return result;
}

std::vector<std::string> MotionHints(const LiveEstimate& e, const IngestSection& g) {
  // A hint names an axis only where it stands out: its sigma above the profile's target, or (with
  // no target) at least 1.5 times the best axis' sigma.
  std::vector<std::string> hints;
  if (!e.ok) return hints;
  static const char* axes[3] = {"x", "y", "z"};
  char buf[256];
  auto worst = [](const Eigen::Vector3d& v, double target, int* axis) {
    v.maxCoeff(axis);
    return target > 0 ? v[*axis] > target : v[*axis] >= 1.5 * v.minCoeff();
  };
  int r = 0, t = 0;
  const Eigen::Vector3d rot_deg = e.sigma_rotation_rad * 180 / M_PI, trans_mm = e.sigma_translation_m * 1e3;
  if (worst(rot_deg, g.target_sigma_rotation_deg, &r)) {
    std::snprintf(buf, sizeof buf, "rotate more about the camera's %s axis (rotation sigma %.4f deg there)", axes[r], rot_deg[r]);
    hints.push_back(buf);
  }
  if (worst(trans_mm, g.target_sigma_translation_mm, &t)) {
    std::snprintf(buf, sizeof buf,
                  "rotate faster about the axes across the camera's %s axis: the lever arm along %s shows in the "
                  "accelerometer through angular rate and acceleration (translation sigma %.3f mm)",
                  axes[t], axes[t], trans_mm[t]);
    hints.push_back(buf);
  }
  if (std::isfinite(e.sigma_timeshift_s) && g.target_sigma_timeshift_ms > 0 && e.sigma_timeshift_s * 1e3 > g.target_sigma_timeshift_ms) {
    std::snprintf(buf, sizeof buf, "move with quicker changes of angular rate: they fix the time offset (sigma %.4f ms)",
                  e.sigma_timeshift_s * 1e3);
    hints.push_back(buf);
  }
  return hints;
}

}  // namespace vical

#include "core/data/dataset.h"
#include "core/data/data_source.h"

#include <cmath>
#include <string>

#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

double ImuNoise::accel_sigma() const { return accelerometer_noise_density * std::sqrt(update_rate); }
double ImuNoise::gyro_sigma() const { return gyroscope_noise_density * std::sqrt(update_rate); }

double ChannelStats::rate_hz() const {
  const double span = static_cast<double>(last_t_ns - first_t_ns) * 1e-9;
  return accepted > 1 && span > 0 ? (accepted - 1) / span : 0.0;
}

namespace {

std::string KnownKeys(const SensorConfig& c) {
  std::string keys;
  for (const auto& [k, v] : c.values) keys += (keys.empty() ? "" : ", ") + k;
  return keys.empty() ? "none" : keys;
}

}  // namespace

std::string SensorConfig::Where(const std::string& key) const {
  const auto it = values.find(key);
  return it == values.end() || it->second.line <= 0 ? path : path + ":" + std::to_string(it->second.line);
}

std::vector<double> SensorConfig::Numbers(const std::string& key, int size) const {
  const auto it = values.find(key);
  if (it == values.end()) VICAL_THROW(path << ": no key '" << key << "' (keys: " << KnownKeys(*this) << ")");
  const Value& v = it->second;
  if (v.is_text) VICAL_THROW(Where(key) << ": " << key << ": expected a number or a list of numbers, got '" << v.text << "'");
  if (size >= 0 && static_cast<int>(v.numbers.size()) != size)
    VICAL_THROW(Where(key) << ": " << key << ": expected " << size << (size == 1 ? " number" : " numbers") << ", got "
                           << v.numbers.size());
  for (double x : v.numbers)
    if (!std::isfinite(x)) VICAL_THROW(Where(key) << ": " << key << ": not a finite number");
  return v.numbers;
}

double SensorConfig::Number(const std::string& key) const { return Numbers(key, 1)[0]; }

std::string SensorConfig::Text(const std::string& key) const {
  const auto it = values.find(key);
  if (it == values.end()) VICAL_THROW(path << ": no key '" << key << "' (keys: " << KnownKeys(*this) << ")");
  if (!it->second.is_text) VICAL_THROW(Where(key) << ": " << key << ": expected a string");
  return it->second.text;
}

bool TimeWindow::Contains(int64_t t_ns, int64_t t0_ns) const {
  const double t = NsToSeconds(t_ns - t0_ns);
  return t >= from_s && (to_s < 0 || t <= to_s);
}

void TimeWindow::Check() const {
  if (from_s < 0) VICAL_THROW("time window: start " << from_s << " s is negative");
  if (to_s >= 0 && to_s <= from_s)
    VICAL_THROW("time window: end " << to_s << " s is not after its start " << from_s << " s");
}

void PixelCaptureOptions::Check() const {
  if (!(gradient_threshold > 0)) VICAL_THROW("pixel capture: gradient_threshold " << gradient_threshold << " must be positive");
  if (margin_px < 0 || margin_px > 10) VICAL_THROW("pixel capture: margin_px " << margin_px << " must be 0 to 10");
  if (!(saturation > 0)) VICAL_THROW("pixel capture: saturation " << saturation << " must be positive");
  if (!(hull_growth >= 0 && hull_growth < 1)) VICAL_THROW("pixel capture: hull_growth " << hull_growth << " must be in [0, 1)");
  if (max_pixels < 1) VICAL_THROW("pixel capture: max_pixels must be at least 1");
}

void CheckDataset(const Dataset& d, const DatasetCheckOptions& options) {
  const auto& imu = d.imu.samples;
  if (imu.size() < 2) VICAL_THROW(d.source << ": IMU stream '" << d.imu.name << "' has "
                                          << imu.size() << " samples; at least 2 are needed");
  if (d.cameras.empty()) VICAL_THROW(d.source << ": no camera stream");
  if (!d.target) VICAL_THROW(d.source << ": no calibration target");
  for (const auto& cam : d.cameras) {
    if (!cam.model) VICAL_THROW(d.source << ": camera '" << cam.name << "' has no camera model");
    int usable = 0;
    for (size_t i = 0; i < cam.frames.size(); ++i) {
      const auto& f = cam.frames[i];
      if (i > 0 && f.t_ns <= cam.frames[i - 1].t_ns)
        VICAL_THROW(d.source << ": camera '" << cam.name << "' timestamps are not strictly "
                             << "increasing at frame " << i << " (t = " << f.t_ns << " ns)");
      for (const auto& c : f.corners) {
        if (!d.target->HasPoint(c.point_id))
          VICAL_THROW(d.source << ": camera '" << cam.name << "' frame t = " << f.t_ns
                               << " ns has corner id " << c.point_id << " outside the target ("
                               << d.target->Describe() << ", ids 0.." << d.target->num_points() - 1
                               << ")");
      }
      if (static_cast<int>(f.corners.size()) >= options.min_corners_per_frame) ++usable;
    }
    if (usable < options.min_frames_with_target)
      VICAL_THROW(d.source << ": camera '" << cam.name << "' has only " << usable
                           << " frames with at least " << options.min_corners_per_frame
                           << " target corners; at least " << options.min_frames_with_target << " are needed"
                           << (cam.detection && cam.detection->skipped > 0 && !cam.detection->problems.empty()
                                   ? " (" + std::to_string(cam.detection->skipped) + " of its " +
                                         std::to_string(cam.detection->images) + " images could not be used, the first: " +
                                         cam.detection->problems.front() + ")"
                                   : std::string()));
    const int64_t cam_begin = cam.frames.front().t_ns, cam_end = cam.frames.back().t_ns;
    const double shift = cam.timeshift_cam_imu_s.value_or(0.0);
    const int64_t begin = cam_begin + SecondsToNs(shift), end = cam_end + SecondsToNs(shift);
    if (end < imu.front().t_ns || begin > imu.back().t_ns)
      VICAL_THROW(d.source << ": camera '" << cam.name << "' time range [" << cam_begin << ", "
                           << cam_end << "] ns does not overlap the IMU time range ["
                           << imu.front().t_ns << ", " << imu.back().t_ns << "] ns");
  }
}

}  // namespace vical

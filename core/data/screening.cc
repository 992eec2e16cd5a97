#include "core/data/screening.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

void ScreeningOptions::Check() const {
  if (!(block_s > 0)) VICAL_THROW("screening.block_s must be positive");
  if (!(quiet_sigmas > 0)) VICAL_THROW("screening.quiet_sigmas must be positive");
  if (!(still_px > 0)) VICAL_THROW("screening.still_px must be positive");
  if (!(min_rest_s > 0)) VICAL_THROW("screening.min_rest_s must be positive");
  if (!(rest_keep_s >= 0) || !(2 * rest_keep_s < min_rest_s))
    VICAL_THROW("screening.rest_keep_s must be at least 0 and less than half of min_rest_s");
  if (!(max_target_gap_s > 0)) VICAL_THROW("screening.max_target_gap_s must be positive");
  if (!(gap_keep_s >= 0) || !(2 * gap_keep_s < max_target_gap_s))
    VICAL_THROW("screening.gap_keep_s must be at least 0 and less than half of max_target_gap_s");
  if (min_corners < 1) VICAL_THROW("screening.min_corners must be at least 1");
  if (!(gyroscope_range >= 0) || !(accelerometer_range >= 0))
    VICAL_THROW("screening: the ranges must be 0 (not given) or positive");
  if (!(saturation_fraction > 0 && saturation_fraction <= 1)) VICAL_THROW("screening.saturation_fraction must be in (0, 1]");
  if (!(saturation_margin_s >= 0)) VICAL_THROW("screening.saturation_margin_s must not be negative");
}

namespace {

std::string Seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f s", s);
  return buf;
}

// Time of a camera frame on the IMU clock, with the camchain's offset where it gives one.
int64_t ImuTime(const CameraStream& cam, int64_t t_cam_ns) {
  return t_cam_ns + SecondsToNs(cam.timeshift_cam_imu_s.value_or(0.0));
}

// Median distance between the corners two frames share; -1 with fewer than 4 in common.
double MedianCornerMotion(const CameraFrame& a, const CameraFrame& b) {
  std::map<int, Eigen::Vector2d> at;
  for (const auto& c : a.corners) at[c.point_id] = c.uv;
  std::vector<double> d;
  for (const auto& c : b.corners) {
    const auto it = at.find(c.point_id);
    if (it != at.end()) d.push_back((c.uv - it->second).norm());
  }
  if (d.size() < 4) return -1;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

class Screener {
 public:
  Screener(const ScreeningOptions& o, Dataset* d) : o_(o), d_(*d), s_(d->imu.samples), t0_(s_.front().t_ns) {}

  void Rests();
  void TargetGaps();
  void Saturation(bool gyro);

 private:
  double Rel(int64_t t_ns) const { return NsToSeconds(t_ns - t0_); }
  // Is the target seen still in [begin, end)? 1 still, 0 moving, -1 not seen (or too few corners in common).
  int TargetStill(int64_t begin, int64_t end) const;

  const ScreeningOptions& o_;
  Dataset& d_;
  const std::vector<ImuSample>& s_;
  const int64_t t0_;
};

int Screener::TargetStill(int64_t begin, int64_t end) const {
  int verdict = -1;
  for (const auto& cam : d_.cameras) {
    const CameraFrame *first = nullptr, *last = nullptr;
    for (const auto& f : cam.frames) {
      const int64_t t = ImuTime(cam, f.t_ns);
      if (t < begin || t >= end || static_cast<int>(f.corners.size()) < o_.min_corners) continue;
      if (!first) first = &f;
      last = &f;
    }
    if (!first || first == last) continue;
    const double motion = MedianCornerMotion(*first, *last);
    if (motion < 0) continue;
    if (motion > o_.still_px) return 0;
    verdict = 1;
  }
  return verdict;
}

void Screener::Rests() {
  const double sg = d_.imu.noise.gyro_sigma(), sa = d_.imu.noise.accel_sigma();
  if (!(sg > 0) || !(sa > 0)) return;  // no noise model: rest cannot be told from motion
  const int64_t block = SecondsToNs(o_.block_s);
  // Quiet blocks: every axis' standard deviation within quiet_sigmas of the white noise, and the
  // target (where seen) still.
  struct Block {
    int64_t begin, end;
    bool quiet;
  };
  std::vector<Block> blocks;
  size_t i = 0;
  while (i < s_.size()) {
    const int64_t begin = s_[i].t_ns, end = begin + block;
    Eigen::Matrix<double, 6, 1> sum = Eigen::Matrix<double, 6, 1>::Zero(), sq = sum;
    size_t n = 0;
    for (; i < s_.size() && s_[i].t_ns < end; ++i, ++n) {
      Eigen::Matrix<double, 6, 1> v;
      v << s_[i].gyro, s_[i].accel;
      sum += v;
      sq += v.cwiseProduct(v);
    }
    bool quiet = n >= 10;
    if (quiet) {
      const Eigen::Matrix<double, 6, 1> var = (sq - sum.cwiseProduct(sum) / n) / (n - 1);
      for (int k = 0; k < 6 && quiet; ++k) {
        const double limit = o_.quiet_sigmas * (k < 3 ? sg : sa);
        quiet = var[k] <= limit * limit;
      }
    }
    if (quiet) quiet = TargetStill(begin, end) != 0;
    blocks.push_back({begin, end, quiet});
  }
  for (size_t b = 0; b < blocks.size();) {
    if (!blocks[b].quiet) {
      ++b;
      continue;
    }
    size_t e = b;
    while (e + 1 < blocks.size() && blocks[e + 1].quiet && blocks[e + 1].begin - blocks[e].end < block) ++e;
    const int64_t begin = blocks[b].begin, end = std::min(blocks[e].end, s_.back().t_ns);
    b = e + 1;
    if (NsToSeconds(end - begin) < o_.min_rest_s) continue;
    DataExclusion x;
    x.kind = "rest";
    x.begin_ns = begin + SecondsToNs(o_.rest_keep_s);
    x.end_ns = end - SecondsToNs(o_.rest_keep_s);
    x.message = d_.imu.name + ": the rig rests from " + Seconds(Rel(begin)) + " to " + Seconds(Rel(end)) + " (" +
                Seconds(NsToSeconds(end - begin)) +
                ": gyroscope and accelerometer within their noise, the target still): its data from " +
                Seconds(Rel(x.begin_ns)) + " to " + Seconds(Rel(x.end_ns)) + " is not used (a rest tells nothing " +
                "about the calibration; " + Seconds(o_.rest_keep_s) + " at each end is kept for gravity and the biases)";
    d_.notes.push_back(x.message);
    d_.exclusions.push_back(std::move(x));
  }
}

void Screener::TargetGaps() {
  const int64_t keep = SecondsToNs(o_.gap_keep_s);
  for (const auto& cam : d_.cameras) {
    const CameraFrame* previous = nullptr;
    for (const auto& f : cam.frames) {
      if (static_cast<int>(f.corners.size()) < o_.min_corners) continue;
      if (previous && NsToSeconds(f.t_ns - previous->t_ns) > o_.max_target_gap_s) {
        const int64_t begin = ImuTime(cam, previous->t_ns), end = ImuTime(cam, f.t_ns);
        DataExclusion x;
        x.kind = "target-gap";
        x.camera = cam.name;
        x.begin_ns = begin + keep;
        x.end_ns = end - keep;
        x.message = cam.name + ": the target is out of view from " + Seconds(Rel(begin)) + " to " + Seconds(Rel(end)) +
                    " (" + Seconds(NsToSeconds(end - begin)) + " without a frame of at least " +
                    std::to_string(o_.min_corners) + " corners): the IMU samples from " + Seconds(Rel(x.begin_ns)) +
                    " to " + Seconds(Rel(x.end_ns)) + " are not used in its calibration (the trajectory there "
                    "would rest on the IMU alone)";
        d_.notes.push_back(x.message);
        d_.exclusions.push_back(std::move(x));
      }
      previous = &f;
    }
  }
}

void Screener::Saturation(bool gyro) {
  const char* sensor = gyro ? "gyroscope" : "accelerometer";
  const char* unit = gyro ? "rad/s" : "m/s^2";
  double range = gyro ? o_.gyroscope_range : o_.accelerometer_range;
  std::string from = "the profile";
  if (!(range > 0)) {
    range = gyro ? d_.imu.noise.gyroscope_range : d_.imu.noise.accelerometer_range;
    from = "imu.yaml";
  }
  auto value = [&](size_t i, int k) { return gyro ? s_[i].gyro[k] : s_[i].accel[k]; };
  std::vector<char> clipped(s_.size(), 0);
  std::string limits;
  if (range > 0) {
    for (size_t i = 0; i < s_.size(); ++i)
      for (int k = 0; k < 3; ++k)
        if (std::abs(value(i, k)) >= o_.saturation_fraction * range) clipped[i] = 1;
    char buf[64];
    std::snprintf(buf, sizeof buf, "+-%.4g %s, from %s", range, unit, from.c_str());
    limits = buf;
  } else {
    // No range given: an axis whose largest (smallest) value repeats in 3 or more consecutive
    // samples is clipped there; white noise never repeats a value, let alone its extreme.
    for (int k = 0; k < 3; ++k) {
      double hi = -INFINITY, lo = INFINITY;
      for (size_t i = 0; i < s_.size(); ++i) hi = std::max(hi, value(i, k)), lo = std::min(lo, value(i, k));
      if (!(hi > lo)) continue;  // a constant axis is dead, not clipped
      for (const double extreme : {hi, lo}) {
        int run = 0, longest = 0;
        for (size_t i = 0; i < s_.size(); ++i) {
          run = value(i, k) == extreme ? run + 1 : 0;
          longest = std::max(longest, run);
        }
        if (longest < 3) continue;
        for (size_t i = 0; i < s_.size(); ++i)
          if (value(i, k) == extreme) clipped[i] = 1;
        char buf[96];
        std::snprintf(buf, sizeof buf, "%s%c axis stuck at %.6g %s", limits.empty() ? "" : ", ", "xyz"[k], extreme, unit);
        limits += buf;
      }
    }
    if (!limits.empty()) limits = "found in the data: " + limits;
  }
  // Stretches of clipped samples (closer than two margins merge), widened by the margin.
  const int64_t margin = SecondsToNs(o_.saturation_margin_s);
  std::vector<DataExclusion> found;
  int64_t clipped_ns = 0;
  for (size_t i = 0; i < s_.size(); ++i) {
    if (!clipped[i]) continue;
    const int64_t begin = s_[i].t_ns - margin, end = s_[i].t_ns + margin + 1;
    if (!found.empty() && begin <= found.back().end_ns + margin) {
      found.back().end_ns = end;
      continue;
    }
    DataExclusion x;
    x.kind = std::string(sensor) + "-saturation";
    x.begin_ns = begin;
    x.end_ns = end;
    found.push_back(x);
  }
  if (found.empty()) return;
  std::string list;
  for (size_t j = 0; j < found.size(); ++j) {
    auto& x = found[j];
    clipped_ns += x.end_ns - x.begin_ns;
    x.message = d_.imu.name + ": " + sensor + " at its range limit from " + Seconds(Rel(x.begin_ns)) + " to " +
                Seconds(Rel(x.end_ns)) + " (margin included): not used";
    if (j < 5) list += (j ? ", " : "") + Seconds(Rel(x.begin_ns)) + "-" + Seconds(Rel(x.end_ns));
  }
  if (found.size() > 5) list += ", ...";
  d_.notes.push_back(d_.imu.name + ": the " + sensor + " is at its range limit (" + limits + ") in " +
                     std::to_string(found.size()) + " stretches from " + Seconds(Rel(found.front().begin_ns)) +
                     " to " + Seconds(Rel(found.back().end_ns)) + " (" + list + "; " +
                     Seconds(NsToSeconds(clipped_ns)) + " in all, " + Seconds(o_.saturation_margin_s) +
                     " around each clipped sample included): the IMU samples there, and the camera frames next to them, are not used");
  for (auto& x : found) d_.exclusions.push_back(std::move(x));
}

}  // namespace

void ScreenDataset(const ScreeningOptions& options, Dataset* dataset) {
  options.Check();
  if (!options.enabled || dataset->imu.samples.size() < 2) return;
  Screener s(options, dataset);
  s.Rests();
  s.TargetGaps();
  s.Saturation(true);
  s.Saturation(false);
  std::stable_sort(dataset->exclusions.begin(), dataset->exclusions.end(),
                   [](const DataExclusion& a, const DataExclusion& b) { return a.begin_ns < b.begin_ns; });
}

}  // namespace vical

#include "core/estimator/imu_alignment.h"

#include <algorithm>
#include <cmath>

#include "core/geometry/kabsch.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {
namespace {

// The reference gyroscope at time t by linear interpolation; false outside its samples.
bool GyroAt(const std::vector<ImuSample>& s, int64_t t, Eigen::Vector3d* w) {
  if (s.empty() || t < s.front().t_ns || t > s.back().t_ns) return false;
  const auto after = std::lower_bound(s.begin(), s.end(), t, [](const ImuSample& a, int64_t x) { return a.t_ns < x; });
  if (after->t_ns == t || after == s.begin()) {
    *w = after->gyro;
    return true;
  }
  const auto before = after - 1;
  const double u = static_cast<double>(t - before->t_ns) / static_cast<double>(after->t_ns - before->t_ns);
  *w = (1 - u) * before->gyro + u * after->gyro;
  return true;
}

}  // namespace

ImuAlignment AlignImu(const ImuStream& reference, const ImuStream& imu, double max_offset_s, const std::string& where) {
  const auto& b = reference.samples;
  const auto& s = imu.samples;
  if (b.size() < 2 || s.size() < 2) VICAL_THROW(where << ": IMU '" << imu.name << "' or '" << reference.name << "' has no samples");
  const int64_t overlap_begin = std::max(b.front().t_ns, s.front().t_ns), overlap_end = std::min(b.back().t_ns, s.back().t_ns);
  if (overlap_end <= overlap_begin)
    VICAL_THROW(where << ": the recordings of IMU '" << imu.name << "' (" << NsToSeconds(s.front().t_ns) << " to "
                      << NsToSeconds(s.back().t_ns) << " s) and of the reference IMU '" << reference.name << "' ("
                      << NsToSeconds(b.front().t_ns) << " to " << NsToSeconds(b.back().t_ns)
                      << " s) do not overlap in time");
  const double overlap_s = NsToSeconds(overlap_end - overlap_begin);
  const double max_lag_s = max_offset_s > 0 ? max_offset_s : overlap_s / 4;
  const int64_t dt = std::max<int64_t>(1, (b.back().t_ns - b.front().t_ns) / static_cast<int64_t>(b.size() - 1));
  const int max_lag = static_cast<int>(SecondsToNs(max_lag_s) / dt);

  // IMU i's |omega| at its samples against the reference's at t_i + L dt.
  auto correlation = [&](double lag, int stride) {
    const int64_t shift = static_cast<int64_t>(std::llround(lag * static_cast<double>(dt)));
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    long n = 0;
    for (size_t k = 0; k < s.size(); k += stride) {
      Eigen::Vector3d w;
      if (!GyroAt(b, s[k].t_ns + shift, &w)) continue;
      const double x = s[k].gyro.norm(), y = w.norm();
      sa += x, sb += y, saa += x * x, sbb += y * y, sab += x * y;
      ++n;
    }
    if (n * stride < static_cast<long>(s.size()) / 4) return -2.0;  // too little overlap at this lag
    const double cov = sab / n - sa * sb / n / n, va = saa / n - sa * sa / n / n, vb = sbb / n - sb * sb / n / n;
    return va > 0 && vb > 0 ? cov / std::sqrt(va * vb) : -2.0;
  };
  const int stride = 4;
  int coarse = 0;
  double best_c = -3;
  for (int L = -max_lag; L <= max_lag; L += stride) {
    const double c = correlation(L, stride);
    if (c > best_c) best_c = c, coarse = L;
  }
  if (best_c < -1.5)
    VICAL_THROW(where << ": IMU '" << imu.name << "' and the reference IMU '" << reference.name
                      << "' overlap too little in time to align their gyroscopes");
  std::vector<double> corr;
  const int lo = coarse - 2 * stride, hi = coarse + 2 * stride;
  for (int L = lo; L <= hi; ++L) corr.push_back(correlation(L, 1));
  const int best = static_cast<int>(std::max_element(corr.begin(), corr.end()) - corr.begin());
  double lag = lo + best;
  if (best > 0 && best + 1 < static_cast<int>(corr.size())) {
    const double cm = corr[best - 1], c0 = corr[best], cp = corr[best + 1], denom = cm - 2 * c0 + cp;
    if (denom < 0) lag += 0.5 * (cm - cp) / denom;
  }
  ImuAlignment out;
  out.xcorr_peak = corr[best];
  out.time_offset_s = lag * NsToSeconds(dt);

  // R_i_b and the bias from the aligned pairs.
  const int64_t shift = SecondsToNs(out.time_offset_s);
  std::vector<Eigen::Vector3d> w_b, w_i;
  for (const ImuSample& x : s) {
    Eigen::Vector3d w;
    if (GyroAt(b, x.t_ns + shift, &w)) w_b.push_back(w), w_i.push_back(x.gyro);
  }
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  for (int it = 0; it < 20; ++it) {
    std::vector<Eigen::Vector3d> target(w_i.size());
    for (size_t k = 0; k < w_i.size(); ++k) target[k] = w_i[k] - bias;
    R = Kabsch(w_b, target);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < w_i.size(); ++k) sum += w_i[k] - R * w_b[k];
    bias = sum / static_cast<double>(w_i.size());
  }
  double sq = 0;
  for (size_t k = 0; k < w_i.size(); ++k) sq += (R * w_b[k] + bias - w_i[k]).squaredNorm();
  out.alignment_rms = std::sqrt(sq / (3.0 * static_cast<double>(w_i.size())));
  out.T_i_b = Pose(R, Eigen::Vector3d::Zero());
  out.gyro_bias = bias;
  return out;
}

}  // namespace vical

#include "core/estimator/initializer.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <opencv2/calib3d.hpp>
#include <thread>

#include "core/geometry/kabsch.h"
#include "core/geometry/so3.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {
namespace {

// Rotation vectors of R_ref^T R_k, kept continuous from one sample to the next.
Eigen::MatrixXd ContinuousRotationVectors(const Eigen::Matrix3d& R_ref,
                                          const std::vector<Eigen::Matrix3d>& R) {
  Eigen::MatrixXd phi(3, R.size());
  for (size_t k = 0; k < R.size(); ++k) {
    Eigen::Vector3d v = LogSO3(R_ref.transpose() * R[k]);
    if (k > 0) {
      const double a = v.norm();
      if (a > 1e-9) {  // the equivalent vector (a - 2 pi) * axis may be closer to the previous one
        const Eigen::Vector3d alt = v * (a - 2 * M_PI) / a;
        if ((alt - phi.col(k - 1)).norm() < (v - phi.col(k - 1)).norm()) v = alt;
      }
    }
    phi.col(k) = v;
  }
  return phi;
}

}  // namespace

void InitializerOptions::Check() const {
  if (min_corners < 4) VICAL_THROW("init.min_corners must be at least 4, got " << min_corners);
  if (!(max_pnp_rms_px > 0)) VICAL_THROW("init.max_pnp_rms_px must be positive");
  if (!(gravity_magnitude > 0)) VICAL_THROW("init.gravity_magnitude must be positive");
  if (!(consistency_window_s >= 0) || !(consistency_margin_deg >= 0))
    VICAL_THROW("init.consistency_window_s and init.consistency_margin_deg must not be negative");
  if (min_segment_frames < 1) VICAL_THROW("init.min_segment_frames must be at least 1");
  if (!(max_gravity_disagreement_deg > 0)) VICAL_THROW("init.max_gravity_disagreement_deg must be positive");
}

bool EstimateFramePose(const CameraModel& camera, const Target& target, const CameraFrame& frame,
                       double max_rms_px, Pose* T_target_cam, double* rms_px) {
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  std::vector<Eigen::Vector3d> p_target;
  for (const auto& c : frame.corners) {
    Eigen::Vector3d ray;
    if (!camera.Unproject(c.uv, &ray)) continue;
    const Eigen::Vector3d p = target.Point(c.point_id);
    obj.emplace_back(p.x(), p.y(), p.z());
    img.emplace_back(ray.x(), ray.y());
    p_target.push_back(p);
  }
  if (obj.size() < 4) return false;
  cv::Mat rvec, tvec;
  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  try {
    if (!cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE)) return false;
    cv::solvePnPRefineLM(obj, img, K, cv::noArray(), rvec, tvec);
  } catch (const cv::Exception&) {
    return false;
  }
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  const Pose T_cam_target(ExpSO3<double>(r),
                          Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  double sq = 0;
  int n = 0;
  for (size_t m = 0; m < frame.corners.size(); ++m) {
    Eigen::Vector2d uv;
    const Eigen::Vector3d p_cam = T_cam_target * target.Point(frame.corners[m].point_id);
    if (!camera.Project(p_cam, &uv)) return false;
    sq += (uv - frame.corners[m].uv).squaredNorm();
    ++n;
  }
  *rms_px = std::sqrt(sq / std::max(n, 1));
  if (!(*rms_px <= max_rms_px)) return false;
  *T_target_cam = T_cam_target.Inverse();
  return true;
}

void FitPoseSpline(const std::vector<int64_t>& t_imu_ns, const std::vector<Pose>& T_target_imu,
                   PoseSpline* pose, double smoothing) {
  VICAL_CHECK(t_imu_ns.size() == T_target_imu.size() && !t_imu_ns.empty());
  std::vector<Eigen::Matrix3d> R;
  Eigen::MatrixXd p(3, T_target_imu.size());
  for (size_t k = 0; k < T_target_imu.size(); ++k) {
    R.push_back(T_target_imu[k].R);
    p.col(k) = T_target_imu[k].t;
  }
  Eigen::MatrixXd values(6, T_target_imu.size());
  values.topRows(3) = ContinuousRotationVectors(pose->R_ref, R);
  values.bottomRows(3) = p;
  FitSpline(t_imu_ns, values, smoothing, &pose->spline);
}

InitialEstimate Initialize(const Dataset& dataset, int camera_index,
                           const InitializerOptions& options, const WarningCallback& warn) {
  options.Check();
  const CameraStream& cam = dataset.cameras.at(camera_index);
  const auto& imu = dataset.imu.samples;
  InitialEstimate est;

  // 1. PnP per frame, frames split over two threads.
  {
    const size_t n = cam.frames.size();
    std::vector<FramePose> poses(n);
    std::vector<char> state(n, 0);  // 0 skipped, 1 pose, 2 rejected
    auto run = [&](size_t begin, size_t end) {
      for (size_t i = begin; i < end; ++i) {
        const auto& f = cam.frames[i];
        if (static_cast<int>(f.corners.size()) < options.min_corners) continue;
        poses[i].frame_index = static_cast<int>(i);
        poses[i].t_ns = f.t_ns;
        state[i] = EstimateFramePose(*cam.model, *dataset.target, f, options.max_pnp_rms_px,
                                     &poses[i].T_target_cam, &poses[i].rms_px)
                       ? 1
                       : 2;
      }
    };
    std::thread worker(run, n / 2, n);
    run(0, n / 2);
    worker.join();
    for (size_t i = 0; i < n; ++i) {
      if (state[i] == 1) est.frame_poses.push_back(poses[i]);
      if (state[i] == 2) ++est.pnp_outliers;
    }
  }
  if (est.frame_poses.size() < 10)
    VICAL_THROW(dataset.source << ": camera '" << cam.name << "': only " << est.frame_poses.size()
                               << " frames gave a target pose by PnP (" << est.pnp_outliers
                               << " failed or exceeded " << options.max_pnp_rms_px
                               << " px RMS); at least 10 are needed. Check the camera intrinsics "
                                  "and the target description.");
  if (est.pnp_outliers > 0 && warn)
    warn(std::to_string(est.pnp_outliers) + " frames of '" + cam.name +
         "' were not used for initialisation (PnP failed or RMS above " +
         std::to_string(options.max_pnp_rms_px) + " px)");

  // Usual frame interval: the median spacing of the frames with a pose.
  int64_t frame_dt_ns = 1'000'000;
  {
    std::vector<int64_t> gaps;
    for (size_t i = 1; i < est.frame_poses.size(); ++i) gaps.push_back(est.frame_poses[i].t_ns - est.frame_poses[i - 1].t_ns);
    std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
    frame_dt_ns = std::max<int64_t>(gaps[gaps.size() / 2], 1'000'000);
  }

  // 1b. Segments of frames whose poses agree with each other.
  const std::vector<FramePose> all_poses = std::move(est.frame_poses);
  est.frame_poses.clear();
  std::vector<std::vector<int>> segments;  // indices into all_poses, in time order
  std::vector<std::string> why_rejected(all_poses.size());
  double max_rate = 0;  // [rad/s]
  for (const auto& s : imu) max_rate = std::max(max_rate, s.gyro.norm());
  {
    const size_t n = all_poses.size();
    std::vector<size_t> parent(n);
    for (size_t i = 0; i < n; ++i) parent[i] = i;
    std::function<size_t(size_t)> root = [&](size_t i) { return parent[i] == i ? i : parent[i] = root(parent[i]); };
    const int64_t window_ns = SecondsToNs(options.consistency_window_s);
    const double margin = options.consistency_margin_deg * M_PI / 180;
    std::vector<char> has_neighbour(n, 0);
    for (size_t i = 0; i < n; ++i)
      for (size_t j = i + 1; j < n && all_poses[j].t_ns - all_poses[i].t_ns <= window_ns; ++j) {
        has_neighbour[i] = has_neighbour[j] = 1;
        const double dt = NsToSeconds(all_poses[j].t_ns - all_poses[i].t_ns);
        const double angle = RotationAngle(all_poses[i].T_target_cam.R.transpose() * all_poses[j].T_target_cam.R);
        if (angle <= max_rate * dt * 1.2 + margin) parent[root(j)] = root(i);
      }
    std::map<size_t, std::vector<int>> groups;
    for (size_t i = 0; i < n; ++i) groups[root(i)].push_back(static_cast<int>(i));
    for (auto& [r, members] : groups) {
      if (static_cast<int>(members.size()) >= options.min_segment_frames) {
        segments.push_back(std::move(members));
        continue;
      }
      char buf[200];
      for (int i : members) {
        if (has_neighbour[i])
          std::snprintf(buf, sizeof buf,
                        "its pose turns against the frames around it by more than the gyroscope's largest rate "
                        "(%.0f deg/s) allows: wrong point ids?",
                        max_rate * 180 / M_PI);
        else
          std::snprintf(buf, sizeof buf, "fewer than %d consecutive frames with a consistent pose (cannot be checked)",
                        options.min_segment_frames);
        why_rejected[i] = buf;
      }
    }
    std::sort(segments.begin(), segments.end(), [](const auto& a, const auto& b) { return a.front() < b.front(); });
  }
  if (segments.empty())
    VICAL_THROW(dataset.source << ": camera '" << cam.name << "': no " << options.min_segment_frames
                               << " consecutive frames have poses that agree with each other; check the point ids "
                                  "of the detections and the camera intrinsics");

  // 2. Camera orientation splines, one per segment: knots every two frame intervals, order 6.
  struct Segment {
    std::vector<int64_t> t_ns;
    PoseSpline spline;
  };
  std::vector<Segment> segs;
  for (const auto& members : segments) {
    Segment g;
    std::vector<Pose> T;
    for (int i : members) {
      g.t_ns.push_back(all_poses[i].t_ns);
      T.push_back(all_poses[i].T_target_cam);
    }
    g.spline = PoseSpline(6, g.t_ns.front(), g.t_ns.back(), std::max<int64_t>(2 * frame_dt_ns, 1'000'000));
    g.spline.R_ref = T[T.size() / 2].R;
    FitPoseSpline(g.t_ns, T, &g.spline);
    segs.push_back(std::move(g));
  }
  // The segment whose detections cover camera-clock time t (a frame pose within 2.5 frame
  // intervals), or -1.
  auto segment_at = [&](int64_t t_cam_ns) -> int {
    for (size_t s = 0; s < segs.size(); ++s) {
      const auto& t = segs[s].t_ns;
      if (t_cam_ns < t.front() || t_cam_ns > t.back()) continue;
      const auto it = std::lower_bound(t.begin(), t.end(), t_cam_ns);
      int64_t gap = std::abs(*it - t_cam_ns);
      if (it != t.begin()) gap = std::min(gap, std::abs(t_cam_ns - *(it - 1)));
      if (gap <= 5 * frame_dt_ns / 2) return static_cast<int>(s);
    }
    return -1;
  };
  auto covered = [&](int64_t t_cam_ns) { return segment_at(t_cam_ns) >= 0; };
  // Camera angular velocity in the camera frame: the same whichever way a segment's target frame
  // is turned, so the time offset and R_cam_imu may use every segment.
  auto cam_omega = [&](int64_t t_cam_ns) {
    const PoseSpline& sp = segs[segment_at(t_cam_ns)].spline;
    return sp.omega_imu(sp.RelativeSeconds(t_cam_ns));
  };
  std::vector<int64_t> pose_times;
  for (const auto& g : segs) pose_times.insert(pose_times.end(), g.t_ns.begin(), g.t_ns.end());
  std::sort(pose_times.begin(), pose_times.end());

  // IMU samples the screening left out for this camera (clipped ones above all) take no part.
  std::vector<char> excluded(imu.size(), 0);
  for (const DataExclusion& x : dataset.exclusions) {
    if (!x.Concerns(cam.name)) continue;
    for (size_t k = 0; k < imu.size(); ++k)
      if (x.Contains(imu[k].t_ns)) excluded[k] = 1;
  }

  // 3. Time offset: normalised cross-correlation of |omega| over lags of whole IMU samples.
  const int64_t imu_dt_ns = (imu.back().t_ns - imu.front().t_ns) / static_cast<int64_t>(imu.size() - 1);
  if (options.timeshift_cam_imu_s) {
    est.timeshift_cam_imu_s = *options.timeshift_cam_imu_s;
  } else {
    const double span_s = NsToSeconds(pose_times.back() - pose_times.front());
    const double max_lag_s = options.max_time_offset_s > 0 ? options.max_time_offset_s : span_s / 2;
    const int max_lag = static_cast<int>(max_lag_s / NsToSeconds(imu_dt_ns));
    // Camera |omega| on the IMU sample grid, indexed by camera time t_k (NaN where uncovered).
    std::vector<double> gyro_mag(imu.size()), cam_mag(imu.size());
    for (size_t k = 0; k < imu.size(); ++k) {
      gyro_mag[k] = excluded[k] ? NAN : imu[k].gyro.norm();
      cam_mag[k] = covered(imu[k].t_ns) ? cam_omega(imu[k].t_ns).norm() : NAN;
    }
    // corr(L): normalised correlation of gyro sample k (IMU time t_k) with the camera at time
    // t_k - d, d = L * dt, i.e. camera sample k - L; every `stride`-th sample is used. Lags with
    // less than a quarter of the samples overlapping are implausible and score -2.
    const int n = static_cast<int>(imu.size());
    auto correlation = [&](int L, int stride) {
      double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
      int cnt = 0;
      for (int k = std::max(0, L); k < std::min(n, n + L); k += stride) {
        const double b = cam_mag[k - L];
        if (std::isnan(b)) continue;
        const double a = gyro_mag[k];
        if (std::isnan(a)) continue;
        sa += a, sb += b, saa += a * a, sbb += b * b, sab += a * b;
        ++cnt;
      }
      if (cnt * stride < n / 4) return -2.0;
      const double cov = sab / cnt - sa * sb / cnt / cnt;
      const double va = saa / cnt - sa * sa / cnt / cnt, vb = sbb / cnt - sb * sb / cnt / cnt;
      return (va > 0 && vb > 0) ? cov / std::sqrt(va * vb) : -2.0;
    };
    // Coarse search over the whole range in steps of `stride` samples (the camera rate limits the
    // signal's bandwidth, so its correlation peak is several frame periods wide), then every lag
    // around the coarse peak.
    const int stride = std::max(1, static_cast<int>(NsToSeconds(frame_dt_ns) / NsToSeconds(imu_dt_ns) / 2));
    int coarse = 0;
    double coarse_best = -3;
    for (int L = -max_lag; L <= max_lag; L += stride) {
      const double c = correlation(L, stride);
      if (c > coarse_best) coarse_best = c, coarse = L;
    }
    if (coarse_best < -1.5)
      VICAL_THROW(dataset.source << ": cannot correlate camera and gyroscope angular velocity: "
                                    "the camera and IMU recordings overlap too little");
    const int lo = std::max(-max_lag, coarse - 2 * stride), hi = std::min(max_lag, coarse + 2 * stride);
    std::vector<double> corr;
    for (int L = lo; L <= hi; ++L) corr.push_back(correlation(L, 1));
    const int best = static_cast<int>(std::max_element(corr.begin(), corr.end()) - corr.begin());
    double lag = lo + best;
    if (best > 0 && best < static_cast<int>(corr.size()) - 1 && corr[best - 1] > -1.5 &&
        corr[best + 1] > -1.5) {
      const double cm = corr[best - 1], c0 = corr[best], cp = corr[best + 1];
      const double denom = cm - 2 * c0 + cp;
      if (denom < 0) lag += 0.5 * (cm - cp) / denom;
    }
    est.xcorr_peak = corr[best];
    est.timeshift_cam_imu_s = lag * NsToSeconds(imu_dt_ns);
    if (est.xcorr_peak < 0.5 && warn)
      warn("weak correlation between camera and gyroscope angular velocity (peak " +
           std::to_string(est.xcorr_peak) + "): the initial time offset may be wrong");
  }
  const int64_t shift_ns = SecondsToNs(est.timeshift_cam_imu_s);

  // Pairs (camera omega at t_k - d, gyro at t_k).
  std::vector<Eigen::Vector3d> w_cam, w_gyro;
  std::vector<size_t> used;
  for (size_t k = 0; k < imu.size(); ++k) {
    const int64_t t_cam = imu[k].t_ns - shift_ns;
    if (excluded[k] || !covered(t_cam)) continue;
    w_cam.push_back(cam_omega(t_cam));
    w_gyro.push_back(imu[k].gyro);
    used.push_back(k);
  }
  if (w_cam.size() < 10)
    VICAL_THROW(dataset.source << ": too few IMU samples overlap the camera detections");

  // 4. R_cam_imu and gyro bias (eq. 44): omega_gyro = R_imu_cam omega_cam + b.
  Eigen::Matrix3d R_imu_cam = Eigen::Matrix3d::Identity();
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  if (options.T_cam_imu) {
    R_imu_cam = options.T_cam_imu->R.transpose();
    for (size_t k = 0; k < w_cam.size(); ++k) bias += w_gyro[k] - R_imu_cam * w_cam[k];
    bias /= static_cast<double>(w_cam.size());
  } else {
    for (int it = 0; it < 20; ++it) {
      std::vector<Eigen::Vector3d> target(w_gyro.size());
      for (size_t k = 0; k < w_gyro.size(); ++k) target[k] = w_gyro[k] - bias;
      R_imu_cam = Kabsch(w_cam, target);
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      for (size_t k = 0; k < w_cam.size(); ++k) b += w_gyro[k] - R_imu_cam * w_cam[k];
      bias = b / static_cast<double>(w_cam.size());
    }
  }
  double sq = 0;
  for (size_t k = 0; k < w_cam.size(); ++k) sq += (R_imu_cam * w_cam[k] + bias - w_gyro[k]).squaredNorm();
  est.gyro_alignment_rms = std::sqrt(sq / (3.0 * w_cam.size()));
  est.gyro_bias = bias;
  est.T_cam_imu = options.T_cam_imu.value_or(Pose(R_imu_cam.transpose(), Eigen::Vector3d::Zero()));

  // 5. Gravity (eqs. 46-47), per segment: the mean specific force in the target frame. A segment
  // whose target frame is turned against the others (its ids are) sees gravity turned with it.
  std::vector<Eigen::Vector3d> seg_f(segs.size(), Eigen::Vector3d::Zero());
  std::vector<int> seg_count(segs.size(), 0);
  for (size_t k : used) {
    const int64_t t_cam = imu[k].t_ns - shift_ns;
    const int s = segment_at(t_cam);
    const PoseSpline& sp = segs[s].spline;
    seg_f[s] += sp.T_target_imu(sp.RelativeSeconds(t_cam)).R * est.T_cam_imu.R * imu[k].accel;
    ++seg_count[s];
  }
  size_t largest = 0;
  for (size_t s = 1; s < segs.size(); ++s)
    if (segments[s].size() > segments[largest].size()) largest = s;
  Eigen::Vector3d mean_f = Eigen::Vector3d::Zero();
  int n_f = 0;
  for (size_t s = 0; s < segs.size(); ++s) {
    bool keep = seg_count[s] > 0;
    if (keep && s != largest && seg_count[largest] > 0) {
      const double angle =
          std::acos(std::clamp(seg_f[s].normalized().dot(seg_f[largest].normalized()), -1.0, 1.0)) * 180 / M_PI;
      if (angle > options.max_gravity_disagreement_deg) {
        keep = false;
        char buf[240];
        std::snprintf(buf, sizeof buf,
                      "gravity in the target frame is %.0f deg from the rest of the recording's for its %zu frames: "
                      "their point ids are probably turned",
                      angle, segments[s].size());
        for (int i : segments[s]) why_rejected[i] = buf;
      }
    } else if (!keep) {
      for (int i : segments[s]) why_rejected[i] = "no IMU samples overlap its segment of frames";
    }
    if (keep) {
      mean_f += seg_f[s];
      n_f += seg_count[s];
    }
  }
  for (size_t i = 0; i < all_poses.size(); ++i) {
    if (why_rejected[i].empty()) {
      est.frame_poses.push_back(all_poses[i]);
    } else {
      est.rejected_frames.push_back({all_poses[i].frame_index, all_poses[i].t_ns, "initialisation", why_rejected[i]});
    }
  }
  if (!est.rejected_frames.empty() && warn)
    warn(std::to_string(est.rejected_frames.size()) + " frames of '" + cam.name +
         "' were rejected because their pose disagrees with their neighbours' (listed in results.json, "
         "initialization.rejected_frames); the first: " +
         std::to_string(est.rejected_frames.front().t_ns) + " ns, " + est.rejected_frames.front().reason);
  {
    double sq = 0, corners = 0;
    for (const auto& fp : est.frame_poses) {
      const double n = static_cast<double>(cam.frames[fp.frame_index].corners.size());
      if (n <= 3) continue;
      sq += n * fp.rms_px * fp.rms_px * (2 * n) / (2 * n - 6);
      corners += n;
    }
    est.pnp_rms_px = corners > 0 ? std::sqrt(sq / corners) : 0;
  }
  if (est.frame_poses.size() < 10)
    VICAL_THROW(dataset.source << ": camera '" << cam.name << "': only " << est.frame_poses.size()
                               << " frames have a pose consistent with the rest of the recording; at least 10 are "
                                  "needed. Check the point ids of the detections and the camera intrinsics.");
  mean_f /= static_cast<double>(std::max(n_f, 1));
  if (mean_f.norm() < 1e-6) VICAL_THROW(dataset.source << ": accelerometer readings average to zero; "
                                                          "gravity cannot be initialised");
  est.gravity_target = -options.gravity_magnitude * mean_f.normalized();
  return est;
}

}  // namespace vical

#include "core/estimator/initializer.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <thread>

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

// Closed-form R minimising sum |R a_k - b_k|^2 (Kabsch).
Eigen::Matrix3d Kabsch(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < a.size(); ++k) H += b[k] * a[k].transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() > 0 ? 1.0 : -1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

}  // namespace

void InitializerOptions::Check() const {
  if (min_corners < 4) VICAL_THROW("init.min_corners must be at least 4, got " << min_corners);
  if (!(max_pnp_rms_px > 0)) VICAL_THROW("init.max_pnp_rms_px must be positive");
  if (!(gravity_magnitude > 0)) VICAL_THROW("init.gravity_magnitude must be positive");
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

  // 2. Camera orientation spline: knots every two frame intervals, order 6.
  const int64_t frame_dt_ns =
      (est.frame_poses.back().t_ns - est.frame_poses.front().t_ns) /
      std::max<int64_t>(1, static_cast<int64_t>(est.frame_poses.size()) - 1);
  PoseSpline cam_spline(6, est.frame_poses.front().t_ns, est.frame_poses.back().t_ns,
                        std::max<int64_t>(2 * frame_dt_ns, 1'000'000));
  {
    std::vector<int64_t> t;
    std::vector<Pose> T;
    for (const auto& fp : est.frame_poses) {
      t.push_back(fp.t_ns);
      T.push_back(fp.T_target_cam);
    }
    cam_spline.R_ref = T[T.size() / 2].R;
    FitPoseSpline(t, T, &cam_spline);
  }
  // Camera-clock times covered by detections (a frame pose within 2.5 frame intervals).
  std::vector<int64_t> pose_times;
  for (const auto& fp : est.frame_poses) pose_times.push_back(fp.t_ns);
  auto covered = [&](int64_t t_cam_ns) {
    if (t_cam_ns < pose_times.front() || t_cam_ns > pose_times.back()) return false;
    const auto it = std::lower_bound(pose_times.begin(), pose_times.end(), t_cam_ns);
    int64_t gap = std::abs(*it - t_cam_ns);
    if (it != pose_times.begin()) gap = std::min(gap, std::abs(t_cam_ns - *(it - 1)));
    return gap <= 5 * frame_dt_ns / 2;
  };
  auto cam_omega = [&](int64_t t_cam_ns) {
    return cam_spline.omega_imu(cam_spline.RelativeSeconds(t_cam_ns));
  };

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
      gyro_mag[k] = imu[k].gyro.norm();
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
    if (!covered(t_cam)) continue;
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

  // 5. Gravity (eqs. 46-47).
  Eigen::Vector3d mean_f = Eigen::Vector3d::Zero();
  for (size_t k : used) {
    const Eigen::Matrix3d R_target_cam =
        cam_spline.T_target_imu(cam_spline.RelativeSeconds(imu[k].t_ns - shift_ns)).R;
    mean_f += R_target_cam * est.T_cam_imu.R * imu[k].accel;
  }
  mean_f /= static_cast<double>(used.size());
  if (mean_f.norm() < 1e-6) VICAL_THROW(dataset.source << ": accelerometer readings average to zero; "
                                                          "gravity cannot be initialised");
  est.gravity_target = -options.gravity_magnitude * mean_f.normalized();
  return est;
}

}  // namespace vical

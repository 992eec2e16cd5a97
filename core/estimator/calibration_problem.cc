#include "core/estimator/calibration_problem.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/estimator/functors/bias_random_walk_error.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {
namespace {

// floor(a / b) for b > 0 and any sign of a.
int64_t FloorDiv(int64_t a, int64_t b) { return a / b - (a % b < 0 ? 1 : 0); }

}  // namespace

void CalibrationOptions::Check() const {
  if (pose_spline_order < 4 || pose_spline_order > UniformBSpline::kMaxOrder)
    VICAL_THROW("pose_spline.order must be in [4, " << UniformBSpline::kMaxOrder << "], got "
                                                    << pose_spline_order);
  if (bias_spline_order < 2 || bias_spline_order > UniformBSpline::kMaxOrder)
    VICAL_THROW("bias_spline.order must be in [2, " << UniformBSpline::kMaxOrder << "], got "
                                                    << bias_spline_order);
  if (!(pose_knots_per_second > 0) || !(bias_knots_per_second > 0))
    VICAL_THROW("knots_per_second must be positive");
  if (!(timeshift_padding_s > 0)) VICAL_THROW("timeshift_padding_s must be positive");
  if (!(camera.sigma_px > 0)) VICAL_THROW("camera.sigma_px must be positive");
  if (!(gyro_noise_scale > 0) || !(accel_noise_scale > 0)) VICAL_THROW("the IMU noise scales must be positive");
}

CalibrationProblem::CalibrationProblem(const Dataset& dataset, int camera_index,
                                       const InitialEstimate& init,
                                       const CalibrationOptions& options, ImuModel* imu_model,
                                       CameraError* camera_error) {
  options.Check();
  const CameraStream& cam = dataset.cameras.at(camera_index);
  const auto& imu = dataset.imu.samples;
  VICAL_CHECK(!init.frame_poses.empty());

  // The splines cover the IMU samples that fall within the camera detections' time range
  // (shifted into IMU time), so every part of the trajectory is observed by the camera.
  const int64_t shift_ns = SecondsToNs(init.timeshift_cam_imu_s);
  const int64_t t_begin = std::max(imu.front().t_ns, init.frame_poses.front().t_ns + shift_ns);
  const int64_t t_end = std::min(imu.back().t_ns, init.frame_poses.back().t_ns + shift_ns);
  if (t_end <= t_begin) VICAL_THROW(dataset.source << ": camera detections and IMU samples do not overlap in time");
  const int64_t pose_dt = SecondsToNs(1.0 / options.pose_knots_per_second);
  const int64_t bias_dt = SecondsToNs(1.0 / options.bias_knots_per_second);
  pose_ = PoseSpline(options.pose_spline_order, t_begin, t_end, pose_dt);
  gyro_bias_ = UniformBSpline::Covering(options.bias_spline_order, 3, t_begin, t_end, bias_dt);
  accel_bias_ = UniformBSpline::Covering(options.bias_spline_order, 3, t_begin, t_end, bias_dt);

  // Initial pose spline from the PnP poses.
  {
    std::vector<int64_t> t;
    std::vector<Pose> T;
    for (const auto& fp : init.frame_poses) {
      t.push_back(fp.t_ns + shift_ns);
      T.push_back(fp.T_target_cam * init.T_cam_imu);
    }
    pose_.R_ref = T[T.size() / 2].R;  // fixed from here on: the factors hold it
    FitPoseSpline(t, T, &pose_);
  }
  for (int i = 0; i < gyro_bias_.num_knots(); ++i) gyro_bias_.knot_vector(i) = init.gyro_bias;

  graph_.config().fixed_groups = options.fixed_groups;
  if (!options.estimate_timeshift) graph_.config().fixed_groups.insert("timeshift_cam_imu");

  graph_.AddSplineVariables("pose_spline", &pose_.spline);
  graph_.AddSplineVariables("gyro_bias", &gyro_bias_);
  graph_.AddSplineVariables("accel_bias", &accel_bias_);

  vars_.pose = &pose_;
  vars_.gyro_bias = &gyro_bias_;
  vars_.accel_bias = &accel_bias_;
  vars_.q_cam_imu = graph_.Allocate(4);
  vars_.t_cam_imu = graph_.Allocate(3);
  vars_.timeshift_cam_imu = graph_.Allocate(1, init.timeshift_cam_imu_s);
  vars_.gravity_target = graph_.Allocate(3);
  vars_.timeshift_center_s = init.timeshift_cam_imu_s;
  vars_.timeshift_padding_s = options.timeshift_padding_s;
  Eigen::Map<Eigen::Quaterniond>(vars_.q_cam_imu) = Eigen::Quaterniond(init.T_cam_imu.R).normalized();
  Eigen::Map<Eigen::Vector3d>(vars_.t_cam_imu) = init.T_cam_imu.t;
  Eigen::Map<Eigen::Vector3d>(vars_.gravity_target) = init.gravity_target;

  auto add = [&](const std::string& name, double* data, int size, ManifoldKind m, const char* unit) -> Variable& {
    Variable v;
    v.name = v.group = name;
    v.data = data;
    v.size = size;
    v.manifold = m;
    v.calibration = true;
    v.unit = unit;
    return graph_.mutable_variables()[graph_.AddVariable(v)];
  };
  add("T_cam_imu.rotation", vars_.q_cam_imu, 4, ManifoldKind::kRotation, "rad");
  add("T_cam_imu.translation", vars_.t_cam_imu, 3, ManifoldKind::kEuclidean, "m");
  Variable& d = add("timeshift_cam_imu", vars_.timeshift_cam_imu, 1, ManifoldKind::kEuclidean, "s");
  d.has_bounds = true;
  d.lower = init.timeshift_cam_imu_s - options.timeshift_padding_s;
  d.upper = init.timeshift_cam_imu_s + options.timeshift_padding_s;
  add("gravity_target", vars_.gravity_target, 3, ManifoldKind::kFixedNorm, "m/s^2");

  // IMU samples inside the splines.
  ImuStream used_imu;
  used_imu.name = dataset.imu.name;
  used_imu.noise = dataset.imu.noise;
  used_imu.noise.gyroscope_noise_density *= options.gyro_noise_scale;
  used_imu.noise.accelerometer_noise_density *= options.accel_noise_scale;
  // Screening's exclusions that concern this camera's calibration (core/data/screening.h), widened
  // to whole spline segments so that the data on either side ends where a segment does, as at the
  // spline's ends. Frames are left out further, by the reach of their factors (the time-offset
  // padding and one spline support), so that no frame factor sees a knot without IMU data.
  struct Interval {
    int64_t begin, end;
  };
  std::vector<Interval> imu_out, frames_out;
  const int64_t reach = SecondsToNs(options.timeshift_padding_s) + options.pose_spline_order * pose_dt;
  {
    const int64_t t0 = pose_.spline.t0_ns();
    auto down = [&](int64_t t) { return t0 + FloorDiv(t - t0, pose_dt) * pose_dt; };
    auto up = [&](int64_t t) { return t0 + (FloorDiv(t - 1 - t0, pose_dt) + 1) * pose_dt; };
    for (const DataExclusion& x : dataset.exclusions) {
      if (!x.Concerns(cam.name)) continue;
      const Interval i{down(x.begin_ns), up(x.end_ns)};
      imu_out.push_back(i);
      frames_out.push_back({i.begin - reach, i.end + reach});
    }
  }
  auto inside = [](const std::vector<Interval>& out, int64_t t) {
    return std::any_of(out.begin(), out.end(), [t](const Interval& i) { return t >= i.begin && t < i.end; });
  };
  // The IMU data between two exclusions fixes the trajectory there only up to its start (pose and
  // velocity), which frames with the target must fix: a stretch with fewer than three of them is
  // left out as well.
  if (!imu_out.empty()) {
    std::sort(imu_out.begin(), imu_out.end(), [](const Interval& a, const Interval& b) { return a.begin < b.begin; });
    std::vector<Interval> islands;
    int64_t from = pose_.spline.t0_ns();
    for (const Interval& i : imu_out) {
      if (i.begin > from) islands.push_back({from, i.begin});
      from = std::max(from, i.end);
    }
    if (from < pose_.spline.end_ns()) islands.push_back({from, pose_.spline.end_ns()});
    for (const Interval& island : islands) {
      int frames_seen = 0;
      for (const auto& f : cam.frames) {
        const int64_t t = f.t_ns + shift_ns;
        if (t >= island.begin && t < island.end && !f.corners.empty() && !inside(frames_out, t)) ++frames_seen;
      }
      if (frames_seen < 3) {
        imu_out.push_back(island);
        frames_out.push_back({island.begin - reach, island.end + reach});
      }
    }
  }
  for (const auto& s : imu)
    if (s.t_ns >= pose_.spline.t0_ns() && s.t_ns < pose_.spline.end_ns() && !inside(imu_out, s.t_ns))
      used_imu.samples.push_back(s);
  imu_samples_used_ = static_cast<int>(used_imu.samples.size());
  imu_model->AddFactors(used_imu, vars_, &graph_);

  // Frames rejected by the initialisation or an earlier fit have no factors.
  // Nor have frames inside an exclusion (their time shifted into the IMU clock).
  const CameraStream* frames = &cam;
  CameraStream kept;
  if (!init.rejected_frames.empty() || !frames_out.empty()) {
    std::vector<char> rejected(cam.frames.size(), 0);
    for (const auto& r : init.rejected_frames)
      if (r.frame_index >= 0 && r.frame_index < static_cast<int>(cam.frames.size())) rejected[r.frame_index] = 1;
    kept = cam;
    kept.frames.clear();
    for (size_t i = 0; i < cam.frames.size(); ++i)
      if (!rejected[i] && !inside(frames_out, cam.frames[i].t_ns + shift_ns)) kept.frames.push_back(cam.frames[i]);
    frames = &kept;
  }
  frames_used_ = camera_error->AddFactors(*frames, *dataset.target, vars_, options.camera, &graph_,
                                          &frames_skipped_);

  // Bias random walks, one factor per segment.
  auto add_walk = [&](UniformBSpline* spline, double sigma_rw, const char* kind) {
    auto cost = std::make_shared<BiasRandomWalkError>(*spline, sigma_rw);
    for (int s = 0; s < spline->num_segments(); ++s) {
      Factor f;
      f.kind = kind;
      f.cost = cost;
      for (int i = 0; i < spline->order(); ++i) f.blocks.push_back(spline->knot(s + i));
      f.num_measurements = 0;
      graph_.AddFactor(std::move(f));
    }
  };
  add_walk(&gyro_bias_, dataset.imu.noise.gyroscope_random_walk, "gyro_bias_walk");
  add_walk(&accel_bias_, dataset.imu.noise.accelerometer_random_walk, "accel_bias_walk");

  // Knots whose support lies inside excluded data have no measurement: held where the initial fit
  // put them (no factor sees them), so the parts on either side share only the calibration and the
  // bias splines, whose random walk spans the gap.
  pose_knots_held_ = graph_.HoldUnused("pose_spline");
}

Pose CalibrationProblem::T_cam_imu() const {
  const Eigen::Map<const Eigen::Quaterniond> q(vars_.q_cam_imu);
  return Pose(q.normalized().toRotationMatrix(), Eigen::Map<const Eigen::Vector3d>(vars_.t_cam_imu));
}

}  // namespace vical

#include "core/estimator/calibration_problem.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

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
  if (!(camera.sigma_px > 0)) VICAL_THROW("reprojection_sigma_px (the corner noise) must be positive, got " << camera.sigma_px);
  for (const auto& [name, sigma] : camera_sigma_px)
    if (!(sigma > 0)) VICAL_THROW("the corner noise of camera '" << name << "' must be positive");
  for (const auto& [name, sigma] : camera_sigma_levels)
    if (!(sigma > 0)) VICAL_THROW("the grey-level noise of camera '" << name << "' must be positive");
  for (const auto& [kind, scale] : imu_noise_scale)
    if (!(scale > 0)) VICAL_THROW("the noise scale of '" << kind << "' must be positive");
  if (!(gyro_noise_scale > 0) || !(accel_noise_scale > 0)) VICAL_THROW("the IMU noise scales must be positive");
}

double CalibrationOptions::ImuNoiseScale(const std::string& kind) const {
  const auto it = imu_noise_scale.find(kind);
  return it != imu_noise_scale.end() ? it->second : 1.0;
}

double CalibrationOptions::CameraSigmaPx(const std::string& camera_name) const {
  const auto it = camera_sigma_px.find(camera_name);
  return it != camera_sigma_px.end() ? it->second : camera.sigma_px;
}

double CalibrationOptions::CameraSigmaLevels(const std::string& camera_name) const {
  const auto it = camera_sigma_levels.find(camera_name);
  return it != camera_sigma_levels.end() ? it->second : camera.direct.sigma_levels;
}

CameraErrorOptions CalibrationOptions::CameraOptions(const std::string& camera_name) const {
  CameraErrorOptions o = camera;
  o.sigma_px = CameraSigmaPx(camera_name);
  o.direct.sigma_levels = CameraSigmaLevels(camera_name);
  return o;
}

CalibrationProblem::CalibrationProblem(const Dataset& dataset, int camera_index, const InitialEstimate& init,
                                       const CalibrationOptions& options, ImuModel* imu_model,
                                       CameraError* camera_error)
    : CalibrationProblem(dataset, std::vector<RigCamera>{RigCamera{camera_index, init, -1}}, options, imu_model,
                         camera_error) {}

CalibrationProblem::CalibrationProblem(const Dataset& dataset, const std::vector<RigCamera>& rig,
                                       const CalibrationOptions& options, ImuModel* imu_model,
                                       CameraError* camera_error, const std::vector<RigImu>& more_imus) {
  options.Check();
  VICAL_CHECK(!rig.empty());
  const auto& imu = dataset.imu.samples;
  const InitialEstimate& first = rig.front().init;
  for (size_t k = 0; k < rig.size(); ++k) {
    VICAL_CHECK(!rig[k].init.frame_poses.empty());
    VICAL_CHECK(rig[k].clock < static_cast<int>(k));
  }
  auto shift_ns = [&](size_t k) { return SecondsToNs(rig[k].init.timeshift_cam_imu_s); };

  // The splines cover the IMU samples that fall within the camera detections' time range (shifted
  // into IMU time, every camera's), so every part of the trajectory is observed by a camera.
  int64_t t_begin = std::numeric_limits<int64_t>::max(), t_end = std::numeric_limits<int64_t>::min();
  for (size_t k = 0; k < rig.size(); ++k) {
    t_begin = std::min(t_begin, rig[k].init.frame_poses.front().t_ns + shift_ns(k));
    t_end = std::max(t_end, rig[k].init.frame_poses.back().t_ns + shift_ns(k));
  }
  t_begin = std::max(imu.front().t_ns, t_begin);
  t_end = std::min(imu.back().t_ns, t_end);
  if (t_end <= t_begin) VICAL_THROW(dataset.source << ": camera detections and IMU samples do not overlap in time");
  const int64_t pose_dt = SecondsToNs(1.0 / options.pose_knots_per_second);
  const int64_t bias_dt = SecondsToNs(1.0 / options.bias_knots_per_second);
  pose_ = PoseSpline(options.pose_spline_order, t_begin, t_end, pose_dt);
  gyro_bias_ = UniformBSpline::Covering(options.bias_spline_order, 3, t_begin, t_end, bias_dt);
  accel_bias_ = UniformBSpline::Covering(options.bias_spline_order, 3, t_begin, t_end, bias_dt);

  // Initial pose spline from the PnP poses of every camera, in time order.
  {
    std::vector<std::pair<int64_t, Pose>> samples;
    for (size_t k = 0; k < rig.size(); ++k)
      for (const auto& fp : rig[k].init.frame_poses)
        samples.push_back({fp.t_ns + shift_ns(k), fp.T_target_cam * rig[k].init.T_cam_imu});
    std::stable_sort(samples.begin(), samples.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<int64_t> t;
    std::vector<Pose> T;
    for (const auto& [t_ns, pose] : samples) {
      t.push_back(t_ns);
      T.push_back(pose);
    }
    pose_.R_ref = T[T.size() / 2].R;  // fixed from here on: the factors hold it
    FitPoseSpline(t, T, &pose_);
  }
  for (int i = 0; i < gyro_bias_.num_knots(); ++i) gyro_bias_.knot_vector(i) = first.gyro_bias;

  graph_.config().fixed_groups = options.fixed_groups;
  if (!options.estimate_timeshift) graph_.config().fixed_groups.insert("timeshift_cam_imu");

  graph_.AddSplineVariables("pose_spline", &pose_.spline);
  graph_.AddSplineVariables("gyro_bias", &gyro_bias_);
  graph_.AddSplineVariables("accel_bias", &accel_bias_);

  // A calibration variable; its group (what fixed_groups and the effects refer to) is the name
  // without the camera's prefix.
  auto add = [&](const std::string& prefix, const std::string& group, double* data, int size, ManifoldKind m,
                 const char* unit) -> Variable& {
    return graph_.AddCalibrationVariableAt(prefix + group, group, data, size, m, unit);
  };
  double* gravity = nullptr;  // allocated after the first camera's variables, as before rigs
  for (size_t k = 0; k < rig.size(); ++k) {
    const InitialEstimate& init = rig[k].init;
    Camera c;
    c.camera_index = rig[k].camera_index;
    CalibrationVariables& v = c.vars;
    v.pose = &pose_;
    v.gyro_bias = &gyro_bias_;
    v.accel_bias = &accel_bias_;
    v.camera_prefix = k == 0 ? std::string() : dataset.cameras.at(c.camera_index).name + ".";
    v.q_cam_imu = graph_.Allocate(4);
    v.t_cam_imu = graph_.Allocate(3);
    Eigen::Map<Eigen::Quaterniond>(v.q_cam_imu) = Eigen::Quaterniond(init.T_cam_imu.R).normalized();
    Eigen::Map<Eigen::Vector3d>(v.t_cam_imu) = init.T_cam_imu.t;
    add(v.camera_prefix, "T_cam_imu.rotation", v.q_cam_imu, 4, ManifoldKind::kRotation, "rad");
    add(v.camera_prefix, "T_cam_imu.translation", v.t_cam_imu, 3, ManifoldKind::kEuclidean, "m");
    v.timeshift_padding_s = options.timeshift_padding_s;
    if (rig[k].clock >= 0) {
      const CalibrationVariables& shared = cameras_.at(rig[k].clock).vars;
      v.clock_prefix = shared.clock_prefix;
      v.timeshift_cam_imu = shared.timeshift_cam_imu;
      v.timeshift_center_s = shared.timeshift_center_s;
    } else {
      v.clock_prefix = v.camera_prefix;
      v.timeshift_cam_imu = graph_.Allocate(1, init.timeshift_cam_imu_s);
      v.timeshift_center_s = init.timeshift_cam_imu_s;
      Variable& d = add(v.camera_prefix, "timeshift_cam_imu", v.timeshift_cam_imu, 1, ManifoldKind::kEuclidean, "s");
      d.has_bounds = true;
      d.lower = init.timeshift_cam_imu_s - options.timeshift_padding_s;
      d.upper = init.timeshift_cam_imu_s + options.timeshift_padding_s;
    }
    if (k == 0) {
      gravity = graph_.Allocate(3);
      Eigen::Map<Eigen::Vector3d> g(gravity);
      g = first.gravity_target;
    }
    cameras_.push_back(std::move(c));
  }
  for (Camera& c : cameras_) c.vars.gravity_target = gravity;
  // The drift of a clock counts from the first timestamp of the cameras on it.
  for (size_t k = 0; k < rig.size(); ++k) {
    const size_t leader = rig[k].clock >= 0 ? static_cast<size_t>(rig[k].clock) : k;
    const auto& frames = dataset.cameras.at(rig[k].camera_index).frames;
    if (frames.empty()) continue;
    int64_t& first_ns = cameras_[leader].vars.clock_first_ns;
    if (first_ns == std::numeric_limits<int64_t>::min() || frames.front().t_ns < first_ns) first_ns = frames.front().t_ns;
  }
  for (size_t k = 0; k < rig.size(); ++k)
    if (rig[k].clock >= 0) cameras_[k].vars.clock_first_ns = cameras_[rig[k].clock].vars.clock_first_ns;
  add("", "gravity_target", gravity, 3, ManifoldKind::kFixedNorm, "m/s^2");

  // IMU samples inside the splines.
  ImuStream used_imu;
  used_imu.name = dataset.imu.name;
  used_imu.noise = dataset.imu.noise;
  used_imu.noise.gyroscope_noise_density *= options.gyro_noise_scale;
  used_imu.noise.accelerometer_noise_density *= options.accel_noise_scale;
  // Screening's exclusions that concern the calibrated cameras (core/data/screening.h), widened to
  // whole spline segments so that the data on either side ends where a segment does, as at the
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
      const bool concerns = std::any_of(rig.begin(), rig.end(), [&](const RigCamera& r) {
        return x.Concerns(dataset.cameras.at(r.camera_index).name);
      });
      if (!concerns) continue;
      const Interval i{down(x.begin_ns), up(x.end_ns)};
      imu_out.push_back(i);
      frames_out.push_back({i.begin - reach, i.end + reach});
    }
  }
  auto inside = [](const std::vector<Interval>& out, int64_t t) {
    return std::any_of(out.begin(), out.end(), [t](const Interval& i) { return t >= i.begin && t < i.end; });
  };
  // The IMU data between two exclusions fixes the trajectory there only up to its start (pose and
  // velocity), which frames with the target must fix: a stretch with fewer than three of them (of
  // any camera) is left out as well.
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
      for (size_t k = 0; k < rig.size(); ++k)
        for (const auto& f : dataset.cameras.at(rig[k].camera_index).frames) {
          const int64_t t = f.t_ns + shift_ns(k);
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
  imu_model->AddFactors(used_imu, variables(), &graph_);

  for (size_t k = 0; k < rig.size(); ++k) {
    const CameraStream& cam = dataset.cameras.at(rig[k].camera_index);
    const InitialEstimate& init = rig[k].init;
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
        if (!rejected[i] && !inside(frames_out, cam.frames[i].t_ns + shift_ns(k))) kept.frames.push_back(cam.frames[i]);
      frames = &kept;
    }
    CameraErrorOptions camera_options = options.CameraOptions(cam.name);
    camera_options.kind = cameras_[k].vars.camera_prefix + camera_error->factor_kind();
    cameras_[k].frames_used = camera_error->AddFactors(*frames, *dataset.target, cameras_[k].vars, camera_options,
                                                       &graph_, &cameras_[k].frames_skipped);
  }

  // A rig's further IMUs: each on its mount and clock, with its own biases and model.
  for (const RigImu& m : more_imus) {
    VICAL_CHECK(m.stream && m.model);
    auto imu_j = std::make_unique<FurtherImu>();
    const std::string prefix = m.stream->name + ".";
    imu_j->gyro_bias = UniformBSpline::Covering(options.bias_spline_order, 3, t_begin, t_end, bias_dt);
    imu_j->accel_bias = UniformBSpline::Covering(options.bias_spline_order, 3, t_begin, t_end, bias_dt);
    for (int i = 0; i < imu_j->gyro_bias.num_knots(); ++i) imu_j->gyro_bias.knot_vector(i) = m.gyro_bias;
    graph_.AddSplineVariables(prefix + "gyro_bias", &imu_j->gyro_bias);
    graph_.AddSplineVariables(prefix + "accel_bias", &imu_j->accel_bias);
    CalibrationVariables& v = imu_j->vars;
    v = variables();  // the pose spline, gravity, the padding
    v.gyro_bias = &imu_j->gyro_bias;
    v.accel_bias = &imu_j->accel_bias;
    v.imu_prefix = prefix;
    v.mount.q_i_b = graph_.Allocate(4);
    v.mount.t_i_b = graph_.Allocate(3);
    v.mount.time_offset = graph_.Allocate(1, m.time_offset_s);
    v.mount.time_offset_center_s = m.time_offset_s;
    Eigen::Map<Eigen::Quaterniond>(v.mount.q_i_b) = Eigen::Quaterniond(m.T_i_b.R).normalized();
    Eigen::Map<Eigen::Vector3d>(v.mount.t_i_b) = m.T_i_b.t;
    add(prefix, "T_i_b.rotation", v.mount.q_i_b, 4, ManifoldKind::kRotation, "rad");
    add(prefix, "T_i_b.translation", v.mount.t_i_b, 3, ManifoldKind::kEuclidean, "m");
    Variable& d = add(prefix, "imu_time_offset", v.mount.time_offset, 1, ManifoldKind::kEuclidean, "s");
    d.has_bounds = true;
    d.lower = m.time_offset_s - options.timeshift_padding_s;
    d.upper = m.time_offset_s + options.timeshift_padding_s;
    // Samples whose padded time on the reference clock, and own time on the bias splines, lie
    // inside the splines and outside the exclusions.
    ImuStream used;
    used.name = m.stream->name;
    used.noise = m.stream->noise;
    used.noise.gyroscope_noise_density *= options.ImuNoiseScale(prefix + "gyroscope");
    used.noise.accelerometer_noise_density *= options.ImuNoiseScale(prefix + "accelerometer");
    const int64_t center = SecondsToNs(m.time_offset_s), pad = SecondsToNs(options.timeshift_padding_s);
    const int64_t reach = pad + options.pose_spline_order * pose_dt;  // the shifted term's knots
    for (const ImuSample& s : m.stream->samples) {
      const int64_t t_b = s.t_ns + center;
      if (t_b - reach < pose_.spline.t0_ns() || t_b + reach >= pose_.spline.end_ns()) continue;
      if (s.t_ns < imu_j->gyro_bias.t0_ns() || s.t_ns >= imu_j->gyro_bias.end_ns()) continue;
      if (inside(imu_out, t_b - pad) || inside(imu_out, t_b + pad)) continue;
      used.samples.push_back(s);
    }
    imu_j->samples_used = static_cast<int>(used.samples.size());
    if (imu_j->samples_used == 0)
      VICAL_THROW(dataset.source << ": IMU '" << m.stream->name << "' has no samples within the time range the cameras "
                                    "and the reference IMU '" << dataset.imu.name << "' cover");
    m.model->AddFactors(used, v, &graph_);
    imus_.push_back(std::move(imu_j));
  }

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
  for (size_t j = 0; j < imus_.size(); ++j) {
    const ImuNoise& noise = more_imus[j].stream->noise;
    const std::string& prefix = imus_[j]->vars.imu_prefix;
    add_walk(&imus_[j]->gyro_bias, noise.gyroscope_random_walk, (prefix + "gyro_bias_walk").c_str());
    add_walk(&imus_[j]->accel_bias, noise.accelerometer_random_walk, (prefix + "accel_bias_walk").c_str());
  }

  // Knots whose support lies inside excluded data have no measurement: held where the initial fit
  // put them (no factor sees them), so the parts on either side share only the calibration and the
  // bias splines, whose random walk spans the gap.
  pose_knots_held_ = graph_.HoldUnused("pose_spline");
}

Pose CalibrationProblem::T_i_b(int j) const {
  const CalibrationVariables& v = imus_.at(j - 1)->vars;
  const Eigen::Map<const Eigen::Quaterniond> q(v.mount.q_i_b);
  return Pose(q.normalized().toRotationMatrix(), Eigen::Map<const Eigen::Vector3d>(v.mount.t_i_b));
}

Pose CalibrationProblem::T_cam_imu(int k) const {
  const CalibrationVariables& v = cameras_.at(k).vars;
  const Eigen::Map<const Eigen::Quaterniond> q(v.q_cam_imu);
  return Pose(q.normalized().toRotationMatrix(), Eigen::Map<const Eigen::Vector3d>(v.t_cam_imu));
}

}  // namespace vical

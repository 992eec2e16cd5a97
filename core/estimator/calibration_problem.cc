#include "core/estimator/calibration_problem.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/estimator/functors/bias_random_walk_error.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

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
  for (const auto& s : imu)
    if (s.t_ns >= pose_.spline.t0_ns() && s.t_ns < pose_.spline.end_ns()) used_imu.samples.push_back(s);
  imu_samples_used_ = static_cast<int>(used_imu.samples.size());
  imu_model->AddFactors(used_imu, vars_, &graph_);

  // Frames rejected by the initialisation or an earlier fit have no factors.
  const CameraStream* frames = &cam;
  CameraStream kept;
  if (!init.rejected_frames.empty()) {
    std::vector<char> rejected(cam.frames.size(), 0);
    for (const auto& r : init.rejected_frames)
      if (r.frame_index >= 0 && r.frame_index < static_cast<int>(cam.frames.size())) rejected[r.frame_index] = 1;
    kept = cam;
    kept.frames.clear();
    for (size_t i = 0; i < cam.frames.size(); ++i)
      if (!rejected[i]) kept.frames.push_back(cam.frames[i]);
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
}

Pose CalibrationProblem::T_cam_imu() const {
  const Eigen::Map<const Eigen::Quaterniond> q(vars_.q_cam_imu);
  return Pose(q.normalized().toRotationMatrix(), Eigen::Map<const Eigen::Vector3d>(vars_.t_cam_imu));
}

}  // namespace vical

#include "core/simulation/simulator.h"

#include <opencv2/core.hpp>

#include "core/simulation/render.h"

#include <atomic>
#include <cmath>
#include <filesystem>
#include <mutex>
#include <random>
#include <thread>

#include "core/geometry/so3.h"
#include "core/estimator/initializer.h"
#include "core/io/asl_writer.h"
#include "core/io/csv.h"
#include "core/io/sensor_io.h"
#include "core/io/image_codec.h"
#include "core/io/json_writer.h"
#include "core/pipeline/report.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

SinusoidTrajectory::SinusoidTrajectory(const TrajectoryOptions& o, const Pose& T_cam_imu, const Eigen::Vector3d& centre) {
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> phase(0.0, 2 * M_PI);
  for (int axis = 0; axis < 6; ++axis) {
    const double amp = axis < 3 ? o.rotation_amplitude_deg[axis] * M_PI / 180.0 : o.translation_amplitude_m[axis - 3];
    double norm = 0;
    for (size_t j = 0; j < o.frequencies_hz.size(); ++j) norm += 1.0 / (j + 1);
    for (size_t j = 0; j < o.frequencies_hz.size(); ++j) {
      // Axes get slightly different frequencies so that the motion is not degenerate.
      const double f = o.frequencies_hz[j] * (1.0 + 0.11 * axis);
      components_[axis].push_back({amp / (j + 1) / norm, 2 * M_PI * f, phase(rng)});
    }
  }
  // At phi = 0 the camera sits distance_m in front of the target centre on the target's +z side
  // (the printed side, as for real Kalibr targets: PnP on EuRoC's detections puts the camera at
  // z ~ +1 m), looking along -z: R_target_cam = Rx(180 deg).
  const Pose T_target_cam0(Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix(),
                           centre + Eigen::Vector3d(0, 0, o.distance_m));
  const Pose T_target_imu0 = T_target_cam0 * T_cam_imu;
  R_base_ = T_target_imu0.R;
  p0_ = T_target_imu0.t;
  rests_ = o.rests;
  ramp_s_ = o.rest_ramp_s;
}

// tau' = 1 - h(t), h the rests' profile: 0 in motion, 1 at rest, a quintic smooth step S(x) =
// 10 x^3 - 15 x^4 + 6 x^5 over ramp_s before and after each rest; tau = t - integral of h.
void SinusoidTrajectory::Warp(double t, double* tau, double* tau_dot, double* tau_ddot) const {
  const double r = ramp_s_;
  auto S = [](double x) { return x * x * x * (10 - 15 * x + 6 * x * x); };
  auto S_dot = [](double x) { return 30 * x * x * (1 - x) * (1 - x); };
  auto S_int = [](double x) { return x * x * x * x * (2.5 - 3 * x + x * x); };  // integral of S over [0, x]
  double H = 0, h = 0, h_dot = 0;
  for (const auto& rest : rests_) {
    const double a = rest.at_s - r, b = rest.at_s, c = rest.at_s + rest.duration_s, e = c + r;
    if (t <= a) break;
    if (t < b) {
      const double x = (t - a) / r;
      H += r * S_int(x), h = S(x), h_dot = S_dot(x) / r;
    } else if (t < c) {
      H += r * S_int(1.0) + (t - b), h = 1, h_dot = 0;
    } else if (t < e) {
      const double x = (t - c) / r;  // 1 - S(x) falling: its integral is x - S_int(x)
      H += r * S_int(1.0) + (c - b) + r * (x - S_int(x)), h = 1 - S(x), h_dot = -S_dot(x) / r;
    } else {
      H += r + (c - b);  // the rest and both ramps (r S_int(1) = r / 2 each)
    }
  }
  *tau = t - H;
  *tau_dot = 1 - h;
  *tau_ddot = -h_dot;
}

SinusoidTrajectory::State SinusoidTrajectory::Evaluate(double t_s) const {
  State s;
  double t = t_s, w = 1, w_dot = 0;  // the motion's time and its derivatives (rests)
  if (!rests_.empty()) Warp(t_s, &t, &w, &w_dot);
  Eigen::Matrix<double, 6, 1> v = Eigen::Matrix<double, 6, 1>::Zero(), d = v, dd = v;
  for (int axis = 0; axis < 6; ++axis)
    for (const auto& c : components_[axis]) {
      const double arg = c.omega * t + c.phase;
      v[axis] += c.amplitude * std::sin(arg);
      d[axis] += c.amplitude * c.omega * std::cos(arg);
      dd[axis] -= c.amplitude * c.omega * c.omega * std::sin(arg);
    }
  // x(tau(t)): x' = x_tau tau', x'' = x_tautau tau'^2 + x_tau tau''.
  dd = dd * (w * w) + d * w_dot;
  d *= w;
  s.phi = v.head<3>();
  s.phi_dot = d.head<3>();
  s.phi_ddot = dd.head<3>();
  s.p = p0_ + v.tail<3>();
  s.p_dot = d.tail<3>();
  s.p_ddot = dd.tail<3>();
  return s;
}

Pose SinusoidTrajectory::T_target_imu(double t) const {
  const State s = Evaluate(t);
  return Pose(R_base_ * ExpSO3<double>(s.phi), s.p);
}

ImuKinematics SinusoidTrajectory::Kinematics(double t, const Eigen::Vector3d& g) const {
  const State s = Evaluate(t);
  ImuKinematics k;
  k.R_target_imu = R_base_ * ExpSO3<double>(s.phi);
  k.omega_imu = BodyAngularVelocity<double>(s.phi, s.phi_dot);
  k.omega_dot_imu = BodyAngularAcceleration<double>(s.phi, s.phi_dot, s.phi_ddot);
  k.a_target = s.p_ddot;
  k.g_target = g;
  return k;
}

SplineTrajectory::SplineTrajectory(const std::string& path, double knots_per_second) {
  std::vector<int64_t> t_ns;
  std::vector<Pose> poses;
  ReadCsv(path, [&](const CsvRow& row) {
    CsvRequireFields(path, row, 8, "t [s], p_x, p_y, p_z [m], q_x, q_y, q_z, q_w");
    double v[8];
    static const char* names[8] = {"t", "p_x", "p_y", "p_z", "q_x", "q_y", "q_z", "q_w"};
    for (int i = 0; i < 8; ++i) v[i] = CsvDouble(path, row, i, names[i]);
    const int64_t t = SecondsToNs(v[0]);
    if (!t_ns.empty() && t <= t_ns.back())
      VICAL_THROW(path << ":" << row.line << ": times must increase");
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3) VICAL_THROW(path << ":" << row.line << ": quaternion is not unit length");
    t_ns.push_back(t);
    poses.emplace_back(q.normalized().toRotationMatrix(), Eigen::Vector3d(v[1], v[2], v[3]));
  });
  if (poses.size() < 10) VICAL_THROW(path << ": a trajectory needs at least 10 poses");
  if (!(knots_per_second > 0)) VICAL_THROW(path << ": trajectory.spline_knots_per_second must be positive");
  for (auto& t : t_ns) t -= t_ns.front();
  duration_s_ = NsToSeconds(t_ns.back());
  spline_ = PoseSpline(6, 0, t_ns.back(), SecondsToNs(1.0 / knots_per_second));
  spline_.R_ref = poses[poses.size() / 2].R;
  FitPoseSpline(t_ns, poses, &spline_, 1e-8);
}

ImuKinematics SplineTrajectory::Kinematics(double t, const Eigen::Vector3d& g) const {
  ImuKinematics k;
  k.R_target_imu = spline_.T_target_imu(t).R;
  k.omega_imu = spline_.omega_imu(t);
  k.omega_dot_imu = spline_.omega_dot_imu(t);
  k.a_target = spline_.accel_target(t);
  k.g_target = g;
  return k;
}

std::unique_ptr<Trajectory> MakeTrajectory(const Scenario& sc, const Eigen::Vector3d& target_centre) {
  if (!sc.trajectory.poses_csv.empty())
    return std::make_unique<SplineTrajectory>(sc.trajectory.poses_csv, sc.trajectory.spline_knots_per_second);
  return std::make_unique<SinusoidTrajectory>(sc.trajectory, sc.T_cam_imu, target_centre);
}

ImuKinematics MountedKinematics(const ImuKinematics& b, const Pose& T_i_b) {
  const Eigen::Matrix3d& R_i_b = T_i_b.R;
  const Eigen::Vector3d p = -(R_i_b.transpose() * T_i_b.t);  // IMU i's origin in b's frame
  ImuKinematics i = b;
  i.R_target_imu = b.R_target_imu * R_i_b.transpose();
  i.omega_imu = R_i_b * b.omega_imu;
  i.omega_dot_imu = R_i_b * b.omega_dot_imu;
  i.a_target = b.a_target + b.R_target_imu * (b.omega_dot_imu.cross(p) + b.omega_imu.cross(b.omega_imu.cross(p)));
  return i;
}

Dataset Simulate(const Scenario& sc, const PluginRegistry& registry, int trial, SimulationTruth* truth) {
  Dataset d;
  d.source = sc.path.empty() ? "simulation" : sc.path;
  d.target = registry.CreateTarget(sc.target);
  CameraModelPtr camera = registry.CreateCameraModel(sc.camera);
  auto imu_model = registry.CreateImuModel(sc.imu_model);
  imu_model->SetIntrinsics(sc.imu_intrinsics);

  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int i = 0; i < d.target->num_points(); ++i) centre += d.target->Point(i);
  centre /= d.target->num_points();
  Scenario motion = sc;
  if (sc.trajectory.vary_per_trial) motion.trajectory.seed += static_cast<uint64_t>(trial);
  const std::unique_ptr<Trajectory> trajectory = MakeTrajectory(motion, centre);
  const Trajectory& traj = *trajectory;
  if (sc.duration_s > traj.duration_s())
    VICAL_THROW(sc.path << ": duration_s " << sc.duration_s << " s is longer than the given trajectory ("
                        << traj.duration_s() << " s)");

  const uint64_t seed = sc.seed + static_cast<uint64_t>(trial);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  auto noise3 = [&](double sigma) -> Eigen::Vector3d { return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)) * sigma; };

  const double shift = sc.timeshifts_cam_imu_s[static_cast<size_t>(trial) % sc.timeshifts_cam_imu_s.size()];
  const int64_t t0_ns = 1'000'000'000'000;  // 1000 s: a non-zero clock like a real recording
  const int64_t imu_dt_ns = SecondsToNs(1.0 / sc.imu_rate_hz);
  const int n_imu = static_cast<int>(sc.duration_s * sc.imu_rate_hz) + 1;

  // IMU samples with bias random walks (discrete: b += sigma_rw sqrt(dt) n).
  d.imu.name = "imu0";
  d.imu.noise = sc.noise;
  d.imu.noise.update_rate = sc.imu_rate_hz;
  Eigen::Vector3d bg = sc.gyro_bias, ba = sc.accel_bias;
  const double dt = NsToSeconds(imu_dt_ns);
  double rate_sum = 0, acc_sum = 0;
  SimulationTruth tr;
  for (int k = 0; k < n_imu; ++k) {
    const int64_t t_ns = t0_ns + k * imu_dt_ns;
    ImuKinematics kin = traj.Kinematics(NsToSeconds(t_ns - t0_ns), sc.gravity_target);
    kin.gyro_bias = bg;
    kin.accel_bias = ba;
    ImuSample s;
    s.t_ns = t_ns;
    imu_model->Predict(kin, &s.gyro, &s.accel);
    s.gyro += noise3(d.imu.noise.gyro_sigma());
    s.accel += noise3(d.imu.noise.accel_sigma());
    d.imu.samples.push_back(s);
    tr.mean_gyro_bias += bg;
    tr.mean_accel_bias += ba;
    rate_sum += kin.omega_imu.norm();
    acc_sum += kin.a_target.norm();
    bg += noise3(sc.noise.gyroscope_random_walk * std::sqrt(dt));
    ba += noise3(sc.noise.accelerometer_random_walk * std::sqrt(dt));
  }

  // Camera frames: the middle of the exposure at IMU time t_true, on a uniform grid of IMU time,
  // stamped t_cam with t_true = t_cam + shift + drift (t_cam - t_cam_first). Frames start and end
  // 0.5 s inside the IMU range so that any offset of the scenario is covered. A rig's cameras take
  // their frames at the same instants (plus their offset from the first camera's clock).
  const int64_t cam_dt_ns = SecondsToNs(1.0 / sc.camera_rate_hz);
  const int64_t margin_ns = kNanosPerSecond / 2;
  auto simulate_camera = [&](const CameraModel& camera, const Pose& T_cam_imu, double cam_shift, double line_delay_s,
                             CameraStream* cam,
                             std::vector<Pose>* T_cam_target_list, std::vector<std::vector<Pose>>* exposure_list,
                             int* frames_with_target, int* corners) {
    const Pose T_imu_cam = T_cam_imu.Inverse();
    const int64_t t_true_first = t0_ns + margin_ns + SecondsToNs(cam_shift - shift);
    const int64_t t_cam_first = t_true_first - SecondsToNs(cam_shift);
    auto T_cam_target_at = [&](double t_s) { return (traj.T_target_imu(t_s) * T_imu_cam).Inverse(); };
    const double half_height = 0.5 * camera.height();
    for (int64_t t_true = t_true_first; t_true <= t0_ns + SecondsToNs(sc.duration_s) - margin_ns; t_true += cam_dt_ns) {
      CameraFrame f;
      f.t_ns = t_cam_first + static_cast<int64_t>(std::llround(static_cast<double>(t_true - t_true_first) /
                                                               (1.0 + sc.timeshift_drift)));
      const double t_mid_s = NsToSeconds(t_true - t0_ns);
      const Pose T_cam_target = T_cam_target_at(t_mid_s);
      T_cam_target_list->push_back(T_cam_target);
      if (sc.render_images && sc.exposure_s > 0) {
        const int instants = sc.render_supersampling * sc.render_supersampling;
        std::vector<Pose> over;
        for (int k = 0; k < instants; ++k)
          over.push_back(T_cam_target_at(t_mid_s + sc.exposure_s * ((k + 0.5) / instants - 0.5)));
        exposure_list->push_back(std::move(over));
      }
      for (int id = 0; id < d.target->num_points(); ++id) {
        const Eigen::Vector3d p_target = sc.target_scale * d.target->Point(id);  // the printed target
        Eigen::Vector3d p_cam = T_cam_target * p_target;
        if (p_cam.z() < 0.05) continue;
        Eigen::Vector2d uv;
        if (!camera.Project(p_cam, &uv)) continue;
        if (line_delay_s != 0) {
          // Rolling shutter: the corner is seen in the row v that is exposed when it is there,
          // t = t_mid + line_delay (v(t) - height/2), solved by fixed-point iteration (a contraction
          // by line_delay dv/dt, about 1e-2).
          bool ok = true;
          for (int it = 0; it < 50; ++it) {
            const Eigen::Vector3d p = T_cam_target_at(t_mid_s + line_delay_s * (uv.y() - half_height)) * p_target;
            Eigen::Vector2d next;
            if (p.z() < 0.05 || !camera.Project(p, &next)) {
              ok = false;
              break;
            }
            const double change = (next - uv).norm();
            uv = next;
            if (change < 1e-9) break;
          }
          if (!ok) continue;
        }
        if (uv.x() < 0 || uv.y() < 0 || uv.x() > camera.width() - 1 || uv.y() > camera.height() - 1) continue;
        uv += Eigen::Vector2d(normal(rng), normal(rng)) * sc.pixel_noise_px;
        f.corners.push_back({id, uv});
      }
      *corners += static_cast<int>(f.corners.size());
      if (!f.corners.empty()) ++*frames_with_target;
      cam->frames.push_back(std::move(f));
    }
  };
  {
    CameraStream cam;
    cam.name = "cam0";
    cam.model = registry.CreateCameraModel(CamchainCamera(sc));  // what the estimator is given
    simulate_camera(*camera, sc.T_cam_imu, shift, sc.line_delay_s, &cam, &tr.T_cam_target, &tr.T_cam_target_exposure,
                    &tr.frames_with_target, &tr.corners);
    tr.frames = static_cast<int>(cam.frames.size());
    d.cameras.push_back(std::move(cam));
  }
  for (const ScenarioCamera& more : sc.more_cameras) {
    CameraTruth t;
    t.name = more.camera.name;
    t.T_cam_imu = more.T_cam_imu;
    t.timeshift_cam_imu_s = shift + more.timeshift_from_first_s;
    t.line_delay_s = more.line_delay_s.value_or(sc.line_delay_s);
    t.intrinsics = more.camera.intrinsics;
    t.distortion_coeffs = more.camera.distortion_coeffs;
    CameraStream cam;
    cam.name = more.camera.name;
    cam.model = registry.CreateCameraModel(more.camera);
    simulate_camera(*cam.model, more.T_cam_imu, t.timeshift_cam_imu_s, t.line_delay_s, &cam, &t.T_cam_target,
                    &t.T_cam_target_exposure, &t.frames_with_target, &t.corners);
    t.frames = static_cast<int>(cam.frames.size());
    d.cameras.push_back(std::move(cam));
    tr.more_cameras.push_back(std::move(t));
  }

  // A rig's further IMUs, each on its own clock (t_imu0 = t_i + time_offset), sampled at the first
  // IMU's rate over the same stretch of its own clock, with its own model, noise and bias walks.
  for (const ScenarioImu& more : sc.more_imus) {
    auto model = registry.CreateImuModel(more.imu_model);
    model->SetIntrinsics(more.intrinsics);
    ImuStream stream;
    stream.name = more.name;
    stream.noise = more.noise;
    stream.noise.update_rate = sc.imu_rate_hz;
    ImuTruth t;
    t.name = more.name;
    t.T_i_b = more.T_i_b;
    t.time_offset_s = more.time_offset_s;
    t.imu_model = more.imu_model;
    t.intrinsics = more.intrinsics;
    Eigen::Vector3d bg_i = more.gyro_bias, ba_i = more.accel_bias;
    for (int k = 0; k < n_imu; ++k) {
      const int64_t t_ns = t0_ns + k * imu_dt_ns;  // its own clock
      const double t_ref_s = NsToSeconds(t_ns - t0_ns) + more.time_offset_s;
      if (t_ref_s < 0 || t_ref_s > sc.duration_s) continue;  // outside the simulated motion
      ImuKinematics kin = MountedKinematics(traj.Kinematics(t_ref_s, sc.gravity_target), more.T_i_b);
      kin.gyro_bias = bg_i;
      kin.accel_bias = ba_i;
      ImuSample s;
      s.t_ns = t_ns;
      model->Predict(kin, &s.gyro, &s.accel);
      s.gyro += noise3(stream.noise.gyro_sigma());
      s.accel += noise3(stream.noise.accel_sigma());
      stream.samples.push_back(s);
      t.mean_gyro_bias += bg_i;
      t.mean_accel_bias += ba_i;
      bg_i += noise3(more.noise.gyroscope_random_walk * std::sqrt(dt));
      ba_i += noise3(more.noise.accelerometer_random_walk * std::sqrt(dt));
    }
    t.samples = static_cast<int>(stream.samples.size());
    if (t.samples > 0) t.mean_gyro_bias /= t.samples, t.mean_accel_bias /= t.samples;
    d.more_imus.push_back(std::move(stream));
    tr.more_imus.push_back(std::move(t));
  }

  // The sensor plugins' streams: each sampled on its own clock (t_imu = t_sensor + time_offset) at
  // its rate over the same stretch, from the plugin's own Predict with its truth, plus white noise
  // of the configured sigma.
  std::map<std::string, int> streams_of_type;
  for (const ScenarioSensor& ss : sc.sensors) {
    auto model = registry.CreateSensor(ss.type);
    SensorConfig truth = ss.config;
    for (const auto& [key, value] : ss.truth.values) truth.values[key] = value;
    if (!truth.Has("update_rate")) truth.values["update_rate"].numbers = {ss.rate_hz};
    model->Configure(truth);
    const std::vector<double> sigma = model->NoiseSigma();
    SensorStream stream;
    stream.type = ss.type;
    stream.name = registry.SensorStreamPrefix(ss.type) + std::to_string(streams_of_type[ss.type]++);
    stream.fields = model->fields();
    if (sigma.size() != stream.fields.size())
      VICAL_THROW("sensor '" << ss.type << "': NoiseSigma() gives " << sigma.size() << " values for " << stream.fields.size()
                             << " fields");
    stream.config = ss.config;
    if (!stream.config.Has("update_rate")) stream.config.values["update_rate"].numbers = {ss.rate_hz};
    const double offset = truth.NumberOr("time_offset", 0.0);
    const int64_t dt_ns = static_cast<int64_t>(std::llround(1e9 / ss.rate_hz));
    for (int64_t t_ns = t0_ns; NsToSeconds(t_ns - t0_ns) <= sc.duration_s; t_ns += dt_ns) {
      const double t_imu_s = NsToSeconds(t_ns - t0_ns) + offset;
      if (t_imu_s < 0 || t_imu_s > sc.duration_s) continue;  // outside the simulated motion
      const ImuKinematics kin = traj.Kinematics(t_imu_s, sc.gravity_target);
      SensorKinematics k;
      k.T_target_imu = Pose(kin.R_target_imu, traj.T_target_imu(t_imu_s).t);
      k.omega_imu = kin.omega_imu;
      k.omega_dot_imu = kin.omega_dot_imu;
      k.a_target = kin.a_target;
      k.g_target = kin.g_target;
      SensorSample x;
      x.t_ns = t_ns;
      x.values = model->Predict(k);
      if (x.values.size() != stream.fields.size())
        VICAL_THROW("sensor '" << ss.type << "': Predict gives " << x.values.size() << " values for " << stream.fields.size()
                               << " fields");
      for (size_t i = 0; i < x.values.size(); ++i) x.values[i] += sigma[i] * normal(rng);
      stream.samples.push_back(std::move(x));
    }
    tr.sensors.push_back({stream.name, stream.type, truth, static_cast<int>(stream.samples.size())});
    d.sensors.push_back(std::move(stream));
  }

  tr.scenario = sc.path;
  tr.trial = trial;
  tr.seed = seed;
  tr.T_cam_imu = sc.T_cam_imu;
  tr.timeshift_cam_imu_s = shift;
  tr.timeshift_drift = sc.timeshift_drift;
  tr.line_delay_s = sc.line_delay_s;
  tr.target_scale = sc.target_scale;
  tr.intrinsics = sc.camera.intrinsics;
  tr.distortion_coeffs = sc.camera.distortion_coeffs;
  tr.gravity_target = sc.gravity_target;
  tr.imu_model = sc.imu_model;
  tr.imu_intrinsics = sc.imu_intrinsics;
  tr.mean_gyro_bias /= n_imu;
  tr.mean_accel_bias /= n_imu;
  tr.mean_angular_rate_deg_s = rate_sum / n_imu * 180 / M_PI;
  tr.mean_acceleration_m_s2 = acc_sum / n_imu;
  tr.imu_samples = n_imu;
  if (truth) *truth = tr;
  return d;
}

void WriteTruthJson(const SimulationTruth& t, const std::string& path) {
  JsonWriter w;
  w.BeginObject();
  w.Key("scenario").Value(t.scenario);
  w.Key("trial").Value(t.trial);
  w.Key("seed").Value(static_cast<long long>(t.seed));
  w.Key("imu_model").Value(t.imu_model);
  w.Key("T_cam_imu").Value(Eigen::MatrixXd(t.T_cam_imu.Matrix()));
  w.Key("timeshift_cam_imu").Value(t.timeshift_cam_imu_s);
  w.Key("gravity_target").Value(Eigen::MatrixXd(t.gravity_target));
  w.Key("timeshift_drift").Value(t.timeshift_drift);
  w.Key("line_delay").Value(t.line_delay_s);
  w.Key("target_scale").Value(t.target_scale);
  w.Key("camera").BeginObject();
  w.Key("intrinsics").Value(t.intrinsics);
  w.Key("distortion_coeffs").Value(t.distortion_coeffs);
  w.EndObject();
  if (!t.more_cameras.empty()) {
    // The whole rig, the first camera included (as results.json's "cameras").
    w.Key("cameras").BeginObject();
    w.Key("cam0").BeginObject();
    w.Key("T_cam_imu").Value(Eigen::MatrixXd(t.T_cam_imu.Matrix()));
    w.Key("timeshift_cam_imu").Value(t.timeshift_cam_imu_s);
    w.EndObject();
    for (const CameraTruth& c : t.more_cameras) {
      w.Key(c.name).BeginObject();
      w.Key("T_cam_imu").Value(Eigen::MatrixXd(c.T_cam_imu.Matrix()));
      w.Key("timeshift_cam_imu").Value(c.timeshift_cam_imu_s);
      w.Key("line_delay").Value(c.line_delay_s);
      w.Key("intrinsics").Value(c.intrinsics);
      w.Key("distortion_coeffs").Value(c.distortion_coeffs);
      w.Key("frames").Value(c.frames);
      w.Key("frames_with_target").Value(c.frames_with_target);
      w.Key("corners").Value(c.corners);
      w.EndObject();
    }
    w.EndObject();
  }
  if (!t.more_imus.empty()) {
    w.Key("imus").BeginObject();
    for (const ImuTruth& m : t.more_imus) {
      w.Key(m.name).BeginObject();
      w.Key("imu_model").Value(m.imu_model);
      w.Key("T_i_b").Value(Eigen::MatrixXd(m.T_i_b.Matrix()));
      w.Key("time_offset").Value(m.time_offset_s);
      WriteImuIntrinsicsJson(w, m.intrinsics);
      w.Key("mean_gyro_bias").Value(Eigen::MatrixXd(m.mean_gyro_bias));
      w.Key("mean_accel_bias").Value(Eigen::MatrixXd(m.mean_accel_bias));
      w.Key("samples").Value(m.samples);
      w.EndObject();
    }
    w.EndObject();
  }
  if (!t.sensors.empty()) {
    w.Key("sensors").BeginObject();
    for (const auto& m : t.sensors) {
      w.Key(m.name).BeginObject();
      w.Key("type").Value(m.type);
      w.Key("samples").Value(m.samples);
      w.Key("truth").BeginObject();
      for (const auto& [key, v] : m.values.values) {
        w.Key(key);
        if (v.is_text) w.Value(v.text);
        else if (v.numbers.size() == 1) w.Value(v.numbers[0]);
        else w.Value(Eigen::MatrixXd(Eigen::Map<const Eigen::VectorXd>(v.numbers.data(), v.numbers.size())));
      }
      w.EndObject();
      w.EndObject();
    }
    w.EndObject();
  }
  WriteImuIntrinsicsJson(w, t.imu_intrinsics);
  w.Key("mean_gyro_bias").Value(Eigen::MatrixXd(t.mean_gyro_bias));
  w.Key("mean_accel_bias").Value(Eigen::MatrixXd(t.mean_accel_bias));
  w.Key("mean_angular_rate_deg_s").Value(t.mean_angular_rate_deg_s);
  w.Key("mean_acceleration_m_s2").Value(t.mean_acceleration_m_s2);
  w.Key("frames").Value(t.frames);
  w.Key("frames_with_target").Value(t.frames_with_target);
  w.Key("corners").Value(t.corners);
  w.Key("imu_samples").Value(t.imu_samples);
  w.EndObject();
  w.WriteFile(path);
}

std::vector<size_t> HotPixels(const Scenario& sc, size_t c, int width, int height) {
  std::vector<size_t> hot;
  if (!(sc.render_hot_pixels > 0)) return hot;
  const size_t n = static_cast<size_t>(width) * height;
  std::mt19937_64 rng(sc.seed * 7777 + c);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  const size_t count = static_cast<size_t>(std::llround(sc.render_hot_pixels * n));
  while (hot.size() < count) hot.push_back(pick(rng));
  return hot;
}

namespace {

// Images instead of corners for camera `c`: one PNG per listed frame, named as in data.csv, each
// frame with its own noise seed (`seed` + frame index) so that the images do not depend on the
// thread count.
void RenderCameraImages(const Scenario& sc, const Dataset& d, size_t c, const std::vector<Pose>& T_cam_target,
                        const std::vector<std::vector<Pose>>& T_cam_target_exposure, uint64_t seed,
                        const std::string& dir, const ImageRenderer* renderer) {
  const auto& stream = d.cameras.at(c);
  VICAL_CHECK(T_cam_target.size() == stream.frames.size());
  const std::filesystem::path cam_dir = std::filesystem::path(dir) / "mav0" / stream.name;
  std::filesystem::remove(cam_dir / "corners.csv");
  std::filesystem::create_directories(cam_dir / "data");
  const PixelRays rays = ComputePixelRays(*stream.model);
  RenderOptions o;
  o.supersampling = sc.render_supersampling;
  o.blur_sigma_px = sc.render_blur_px;
  const double noise_sigma = c == 0 ? sc.render_noise : sc.more_cameras.at(c - 1).render_noise.value_or(sc.render_noise);
  o.noise_sigma = noise_sigma;
  o.light_gradient_x = sc.render_light_gradient.x();
  o.light_gradient_y = sc.render_light_gradient.y();
  o.vignetting = sc.render_vignetting;
  o.white = sc.render_white, o.black = sc.render_black;
  RenderSettings settings;
  settings.black = o.black, settings.white = o.white, settings.background = o.background;
  settings.blur_sigma_px = o.blur_sigma_px;
  settings.light_gradient_x = o.light_gradient_x, settings.light_gradient_y = o.light_gradient_y;
  settings.vignetting = o.vignetting;
  const bool motion_blur = !T_cam_target_exposure.empty();
  VICAL_CHECK(!motion_blur || T_cam_target_exposure.size() == stream.frames.size());
  // The sensor's hot pixels: the same in every image of this camera.
  const std::vector<size_t> hot = HotPixels(sc, c, stream.model->width(), stream.model->height());
  const uint8_t hot_level = static_cast<uint8_t>(std::lround(sc.render_hot_level));
  std::atomic<size_t> next{0};
  std::mutex failure_mutex;
  std::string failure;
  auto work = [&] {
    RenderOptions mine = o;
    for (size_t i = next++; i < stream.frames.size(); i = next++) {
      mine.seed = seed + i;
      try {
        RenderedImage img;
        if (renderer) {
          // A plugin's image formation, then the same noise as render.h's.
          const std::vector<float> levels =
              renderer->Render(motion_blur ? T_cam_target_exposure[i] : std::vector<Pose>{T_cam_target[i]}, settings);
          img.width = stream.model->width(), img.height = stream.model->height();
          VICAL_CHECK(levels.size() == static_cast<size_t>(img.width) * img.height);
          std::mt19937_64 rng(mine.seed);
          std::normal_distribution<double> noise(0, noise_sigma > 0 ? noise_sigma : 1);
          img.pixels.resize(levels.size());
          for (size_t k = 0; k < levels.size(); ++k)
            img.pixels[k] = cv::saturate_cast<uint8_t>(levels[k] + (noise_sigma > 0 ? noise(rng) : 0.0));
        } else {
          img = motion_blur ? RenderTargetDuringExposure(rays, *d.target, T_cam_target_exposure[i], mine)
                            : RenderTarget(rays, *d.target, T_cam_target[i], mine);
        }
        for (size_t k : hot) img.pixels[k] = hot_level;
        const std::string path = (cam_dir / "data" / (std::to_string(stream.frames[i].t_ns) + ".png")).string();
        const cv::Mat m(img.height, img.width, CV_8UC1, const_cast<uint8_t*>(img.pixels.data()));
        WriteImageFile(path, m);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (failure.empty()) failure = e.what();
        next = stream.frames.size();
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned k = 1; k < std::max(1u, std::thread::hardware_concurrency()); ++k) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (!failure.empty()) VICAL_THROW(failure);
}

}  // namespace

void WriteSimulation(const Scenario& sc, const Dataset& d, const SimulationTruth& truth, const std::string& dir,
                     const PluginRegistry* registry) {
  KalibrImu imu;
  imu.noise = d.imu.noise;
  imu.rostopic = "/imu0";
  std::vector<KalibrCamera> camchain = {CamchainCamera(sc)};
  for (const ScenarioCamera& more : sc.more_cameras) camchain.push_back(more.camera);
  for (KalibrCamera& c : camchain) c.rostopic = "/" + c.name + "/image_raw";
  WriteAslDataset(d, camchain, imu, sc.target, dir);
  for (const SensorStream& s : d.sensors)
    WriteSensorStream(s, (std::filesystem::path(dir) / "mav0" / s.name).string());
  WriteTruthJson(truth, (std::filesystem::path(dir) / "truth.json").string());
  if (!sc.render_images) return;
  VICAL_CHECK(d.cameras.size() == 1 + truth.more_cameras.size());
  for (size_t c = 0; c < d.cameras.size(); ++c) {
    const std::vector<Pose>& poses = c == 0 ? truth.T_cam_target : truth.more_cameras[c - 1].T_cam_target;
    const std::vector<std::vector<Pose>>& exposure =
        c == 0 ? truth.T_cam_target_exposure : truth.more_cameras[c - 1].T_cam_target_exposure;
    std::unique_ptr<ImageRenderer> renderer;
    if (!sc.renderer.empty()) {
      if (!registry) VICAL_THROW(sc.path << ": camera.renderer '" << sc.renderer << "' needs the plugin registry");
      renderer = registry->CreateImageRenderer(sc.renderer, d.cameras[c].model, d.target);
    }
    RenderCameraImages(sc, d, c, poses, exposure, truth.seed * 100003 + c * 7919, dir, renderer.get());
  }
}

}  // namespace vical

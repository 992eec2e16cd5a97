#include "core/pipeline/controller.h"

#include <Eigen/Geometry>
#include <chrono>
#include <functional>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>

#include "core/estimator/calibration_problem.h"
#include "core/pipeline/model_space.h"
#include "core/estimator/imu_alignment.h"
#include "core/geometry/so3.h"
#include "core/diagnostics/pose_statistics.h"
#include "core/pipeline/fit_plots.h"
#include "core/pipeline/model_space.h"
#include "core/pipeline/plugin_abi.h"
#include "core/pipeline/rig.h"
#include "core/solver/fixed_information.h"
#include "core/util/error.h"
#include "core/util/memory.h"

namespace vical {
namespace {

using Clock = std::chrono::steady_clock;

class StageTimer {
 public:
  StageTimer(CalibrationReport* r, const RunCallbacks& cb, const std::string& stage)
      : r_(r), cb_(cb), stage_(stage), t0_(Clock::now()) {
    ThrowIfStopped(cb_.stop, "before the stage '" + stage + "'");
    if (cb_.progress) cb_.progress({stage_, 0.0, ""});
  }
  ~StageTimer() {
    r_->stage_wall_s[stage_] = std::chrono::duration<double>(Clock::now() - t0_).count();
    r_->stage_peak_rss_mib[stage_] = PeakResidentMiB();
    if (cb_.progress) cb_.progress({stage_, 1.0, ""});
  }

 private:
  CalibrationReport* r_;
  const RunCallbacks& cb_;
  std::string stage_;
  Clock::time_point t0_;
};

// Per kind of measurement; `cost`: 1/2 the squared norm of every whitened residual, priors included.
std::map<std::string, ResidualStats> ResidualStatistics(const EstimatorGraph& graph, double* cost) {
  const auto residuals = EvaluateResiduals(graph);
  *cost = 0;
  for (const auto& r : residuals)
    for (double v : r) *cost += 0.5 * v * v;
  struct Acc {
    double sq = 0, norm = 0, wsq = 0;
    long n = 0, comps = 0;
  };
  std::map<std::string, Acc> acc;
  for (size_t i = 0; i < graph.factors().size(); ++i) {
    const Factor& f = graph.factors()[i];
    if (f.measurement_dim == 0) continue;
    Acc& a = acc[f.kind];
    const auto& r = residuals[i];
    for (size_t m = 0; m + f.measurement_dim <= r.size(); m += f.measurement_dim) {
      double s = 0;
      for (int c = 0; c < f.measurement_dim; ++c) s += r[m + c] * r[m + c];
      a.wsq += s;
      a.comps += f.measurement_dim;
      s *= f.sigma * f.sigma;
      a.sq += s;
      a.norm += std::sqrt(s);
      ++a.n;
    }
  }
  std::map<std::string, ResidualStats> out;
  for (const auto& [kind, a] : acc) {
    ResidualStats st;
    st.count = static_cast<int>(a.n);
    st.components = a.comps;
    if (a.n > 0) {
      st.rms = std::sqrt(a.sq / a.n);
      st.mean_norm = a.norm / a.n;
      st.normalized_rms = std::sqrt(a.wsq / a.comps);
    }
    out[kind] = st;
  }
  return out;
}

}  // namespace

void ExcludeFrames(const Profile& profile, Dataset* d) {
  const std::string where = (profile.path.empty() ? std::string("profile") : profile.path) + ": data.exclude_frames";
  for (const auto& entry : profile.data.exclude_frames) {
    const std::string& camera = entry.first;  // a plain reference: lambdas capture it (clang 14 refuses bindings)
    const std::vector<int64_t>& stamps = entry.second;
    auto cam = std::find_if(d->cameras.begin(), d->cameras.end(), [&](const CameraStream& c) { return c.name == camera; });
    if (cam == d->cameras.end()) {
      std::string known;
      for (const auto& c : d->cameras) known += (known.empty() ? "" : ", ") + c.name;
      VICAL_THROW(where << ": no camera '" << camera << "' in " << d->source << " (its cameras: " << known << ")");
    }
    const std::set<int64_t> drop(stamps.begin(), stamps.end());
    std::set<int64_t> found;
    std::vector<CameraFrame> kept;
    for (CameraFrame& f : cam->frames) {
      if (drop.count(f.t_ns)) {
        found.insert(f.t_ns);
        d->excluded_frames.push_back({camera, f.t_ns, static_cast<int>(f.corners.size())});
      } else {
        kept.push_back(std::move(f));
      }
    }
    for (int64_t t : drop)
      if (!found.count(t))
        VICAL_THROW(where << "." << camera << ": " << t << " is not the timestamp of a frame of '" << camera
                          << "' with the target in " << d->source);
    cam->frames = std::move(kept);
    if (!drop.empty())
      d->notes.push_back(std::to_string(drop.size()) + " frames of '" + camera + "' excluded by the profile (" + where + ")");
  }
}

Dataset LoadDataset(const Profile& profile, const PluginRegistry& registry, const RunCallbacks& cb,
                    const LoadOptions& options) {
  const ScopedStopCheck stop_scope(cb.stop);
  const auto t_start = Clock::now();
  if (profile.data.path.empty())
    VICAL_THROW((profile.path.empty() ? std::string("profile") : profile.path)
                << ": no dataset given (set data.path in the profile or pass --data)");
  auto source = registry.CreateDataSource(profile.data.source);
  DataSourceRequest req;
  req.path = profile.data.path;
  req.camchain_yaml = profile.data.camchain;
  req.imu_yaml = profile.data.imu;
  req.target_yaml = profile.data.target;
  req.topics = profile.data.topics;
  req.window = profile.data.time_window;
  req.detection_cache_dir = !profile.data.detection_cache.empty() ? profile.data.detection_cache
                            : !options.output_dir.empty()        ? options.output_dir + "/detections"
                                                                 : std::string();
  req.redetect = options.redetect;
  req.max_message_bytes = static_cast<size_t>(profile.ingest.max_message_mib * 1024 * 1024);
  req.on_image = options.on_image;
  req.cameras_only = options.cameras_only;
  // An error on the images' grey levels (the direct error) needs their pixels kept.
  if (!options.cameras_only && registry.CreateCameraError(profile.model.camera_error)->uses_pixels()) {
    req.pixel_capture = profile.estimation.camera.direct.capture;
    req.pixel_capture.enabled = true;
  }
  if (profile.data.imus.size() > 1) req.more_imus.assign(profile.data.imus.begin() + 1, profile.data.imus.end());
  req.progress = cb.progress;
  req.warn = cb.warn;
  req.stop = cb.stop;
  ThrowIfStopped(cb.stop, "before loading " + req.path);
  Dataset d = source->Load(req);
  ExcludeFrames(profile, &d);
  if (!options.cameras_only) ScreenDataset(profile.screening, &d);
  d.load_wall_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  return d;
}

namespace {

// Sets a model's estimated effects; a user error names the profile's model.effects.
template <typename Model>
void SetEffects(const Profile& profile, const std::vector<std::string>& effects, Model* model) {
  try {
    model->SetEstimatedEffects(effects);
  } catch (const Error& e) {
    VICAL_THROW((profile.model.effects_where.empty() ? std::string("profile") : profile.model.effects_where)
                << ": model.effects: " << e.what());
  }
}

}  // namespace

Profile CheckProfile(const std::string& file, PluginRegistry* registry) {
  const Profile p = LoadProfile(file);
  for (const auto& dir : p.plugin_path) LoadPluginPath(dir, registry);
  // model.effects as a calibration takes them: the IMU model's, the camera error's and the sensor
  // plugins' (an effect none of them has is named with the known ones).
  const Profile resolved = ResolveEffects(p, *registry);
  CreateImuModel(resolved, *registry);
  CreateCameraError(resolved, *registry);
  registry->CreateDataSource(p.data.source);
  return p;
}

std::unique_ptr<ImuModel> CreateImuModel(const Profile& profile, const PluginRegistry& registry) {
  auto model = registry.CreateImuModel(profile.model.imu_model);
  SetEffects(profile, profile.model.imu_effects, model.get());
  return model;
}

Profile ResolveEffects(const Profile& profile, const PluginRegistry& registry) {
  Profile p = profile;
  const auto camera_effects = registry.CreateCameraError(profile.model.camera_error)->effects();
  const auto imu_effects = registry.CreateImuModel(profile.model.imu_model)->effects();
  const std::set<std::string> sensor_effects = SensorPluginEffects(registry);
  std::vector<std::string> imu;
  for (const auto& e : profile.model.imu_effects) {
    // A rig's further camera's effect carries its name ("cam1.rolling-shutter"); IMU effects have none.
    const auto [camera, base] = SplitEffectName(e);
    const bool is_camera = std::find(camera_effects.begin(), camera_effects.end(), base) != camera_effects.end();
    const bool is_imu = camera.empty() && std::find(imu_effects.begin(), imu_effects.end(), e) != imu_effects.end();
    // A sensor plugin's effect, for all its streams or for one ("mag1.mag-soft-iron").
    const bool is_sensor = !is_camera && !is_imu && sensor_effects.count(base) > 0;
    if (is_sensor) {
      if (std::find(p.model.sensor_effects.begin(), p.model.sensor_effects.end(), e) == p.model.sensor_effects.end())
        p.model.sensor_effects.push_back(e);
      continue;
    }
    if (!is_camera && !is_imu) {
      std::string known = "time-offset";
      for (const auto& k : imu_effects) known += ", " + k;
      for (const auto& k : camera_effects) known += ", " + k;
      for (const auto& k : sensor_effects) known += ", " + k;
      VICAL_THROW((profile.model.effects_where.empty() ? std::string("profile") : profile.model.effects_where)
                  << ": model.effects: neither IMU model '" << profile.model.imu_model << "', camera error '"
                  << profile.model.camera_error << "' nor any sensor plugin has an effect '" << e << "' (known: "
                  << known << ")");
    }
    if (!is_camera) imu.push_back(e);
    else if (std::find(p.model.camera_effects.begin(), p.model.camera_effects.end(), e) == p.model.camera_effects.end())
      p.model.camera_effects.push_back(e);
  }
  p.model.imu_effects = imu;
  return p;
}

std::unique_ptr<CameraError> CreateCameraError(const Profile& profile, const PluginRegistry& registry) {
  auto error = registry.CreateCameraError(profile.model.camera_error);
  SetEffects(profile, profile.model.camera_effects, error.get());
  return error;
}

namespace {

// The 1-sigma of each coordinate of variable `name` (n of them): zero for a held variable (zero
// uncertainty by assumption), NaN where the covariance has none.
Eigen::VectorXd VariableSigma(const EstimatorGraph& g, const CovarianceResult& cov, const std::string& name, int n) {
  const Variable* v = g.Find(name);
  if (v && !g.IsFree(*v)) return Eigen::VectorXd::Zero(n);
  if (!cov.ok || !cov.blocks.count(name)) return Eigen::VectorXd::Constant(n, NAN);
  return cov.blocks.at(name).diagonal().cwiseMax(0.0).cwiseSqrt();
}

// The residual statistics of factor kind `kind`; empty where the fit has none.
ResidualStats ResidualsOf(const CalibrationReport& report, const std::string& kind) {
  const auto it = report.residuals.find(kind);
  return it != report.residuals.end() ? it->second : ResidualStats();
}

// Per camera of the rig: T_cam_imu, time offset, their sigmas, T_cn_cnm1 with its covariance, and
// the corner residuals.
void FillRigCameras(const CalibrationProblem& problem, const CovarianceResult& cov, CalibrationReport* report) {
  auto sigma = [&](const std::string& name, int n) { return VariableSigma(problem.graph(), cov, name, n); };
  // Rows of [rotation, translation] of camera k's T_cam_imu in the joint covariance.
  auto rows = [&](int k, std::vector<int>* index) {
    for (const char* part : {"T_cam_imu.rotation", "T_cam_imu.translation"}) {
      const std::string name = problem.camera_variables(k).camera_prefix + part;
      if (!cov.offsets.count(name)) return false;
      for (int i = 0; i < 3; ++i) index->push_back(cov.offsets.at(name) + i);
    }
    return true;
  };
  for (int k = 0; k < problem.num_cameras(); ++k) {
    RigCameraResult& c = report->cameras.at(k);
    const CalibrationVariables& v = problem.camera_variables(k);
    c.T_cam_imu = problem.T_cam_imu(k);
    c.timeshift_cam_imu_s = problem.timeshift_cam_imu_s(k);
    c.sigma_rotation_rad = sigma(v.camera_prefix + "T_cam_imu.rotation", 3);
    c.sigma_translation_m = sigma(v.camera_prefix + "T_cam_imu.translation", 3);
    c.sigma_timeshift_s = sigma(v.clock_prefix + "timeshift_cam_imu", 1)[0];
    c.reprojection = ResidualsOf(*report, v.camera_prefix + "reprojection");
    c.has_T_cn_cnm1 = k > 0;
    if (k == 0) continue;
    const RigCameraResult& prev = report->cameras.at(k - 1);
    c.previous = prev.name;
    c.T_cn_cnm1 = c.T_cam_imu * prev.T_cam_imu.Inverse();
    c.covariance_T_cn_cnm1.setConstant(NAN);
    std::vector<int> index;
    if (cov.ok && rows(k, &index) && rows(k - 1, &index)) {
      Eigen::Matrix<double, 12, 12> C;
      for (int a = 0; a < 12; ++a)
        for (int b = 0; b < 12; ++b) C(a, b) = cov.joint(index[a], index[b]);
      c.covariance_T_cn_cnm1 = ComposedCovariance(c.T_cam_imu, prev.T_cam_imu, C);
    }
    const Eigen::Matrix<double, 6, 1> s = c.covariance_T_cn_cnm1.diagonal().cwiseMax(0.0).cwiseSqrt();
    c.sigma_T_cn_cnm1_rotation_rad = s.head<3>();
    c.sigma_T_cn_cnm1_translation_m = s.tail<3>();
  }
}

// Per further IMU of the rig: T_i_b, its time offset, their sigmas, its model's intrinsics and its
// residuals.
void FillRigImus(const CalibrationProblem& problem, const CovarianceResult& cov,
                 const std::vector<std::unique_ptr<ImuModel>>& models, CalibrationReport* report) {
  auto sigma = [&](const std::string& name, int n) { return VariableSigma(problem.graph(), cov, name, n); };
  for (int j = 1; j < problem.num_imus(); ++j) {
    RigImuResult& r = report->imus.at(j - 1);
    const std::string& prefix = problem.imu_variables(j).imu_prefix;
    r.T_i_b = problem.T_i_b(j);
    r.time_offset_s = problem.imu_time_offset_s(j);
    r.sigma_rotation_rad = sigma(prefix + "T_i_b.rotation", 3);
    r.sigma_translation_m = sigma(prefix + "T_i_b.translation", 3);
    r.sigma_time_offset_s = sigma(prefix + "imu_time_offset", 1)[0];
    r.intrinsics = models.at(j - 1)->Intrinsics();
    r.gyroscope = ResidualsOf(*report, prefix + "gyroscope");
    r.accelerometer = ResidualsOf(*report, prefix + "accelerometer");
  }
}

// The report fields that come from the fitted problem and its covariance.
void FillReport(const Dataset& dataset, FittedCalibration* fit, const CovarianceResult& cov, const RunCallbacks& cb,
                const std::function<void(const std::string&)>& warn) {
  CalibrationReport& report = fit->report;
  const Profile& profile = fit->profile;
  CalibrationProblem* problem = fit->problem.get();
  report.T_cam_imu = problem->T_cam_imu();
  report.timeshift_cam_imu_s = problem->timeshift_cam_imu_s();
  report.gravity_target = problem->gravity_target();
  for (int k = 0; k < problem->num_cameras(); ++k) {
    const CalibrationVariables& v = problem->camera_variables(k);
    if (v.clock_prefix != v.camera_prefix) continue;  // shares an earlier camera's offset
    const auto& d_var = *problem->graph().Find(v.clock_prefix + "timeshift_cam_imu");
    const double d = *v.timeshift_cam_imu;
    if (problem->graph().IsFree(d_var) && (d <= d_var.lower + 1e-6 || d >= d_var.upper - 1e-6))
      warn("the time offset" + (k == 0 ? std::string() : " of '" + report.cameras[k].name + "'") +
           " reached the edge of its padded interval (+-" + std::to_string(profile.estimation.timeshift_padding_s) +
           " s around the initial value): increase estimation.timeshift_padding_s");
  }
  const auto& d_var = *problem->graph().Find("timeshift_cam_imu");

  report.covariance_ok = cov.ok;
  report.covariance_message = cov.message;
  if (!cov.ok) warn("covariance not available: " + cov.message);

  report.parameters.clear();
  for (const Variable& v : problem->graph().variables()) {
    if (!v.calibration || !problem->graph().IsFree(v)) continue;  // only estimated quantities are listed
    ParameterEstimate pe;
    pe.name = v.name;
    pe.value = Eigen::Map<const Eigen::VectorXd>(v.data, v.size);
    const int tangent = v.manifold == ManifoldKind::kFixedNorm ? v.size : v.tangent_size();
    pe.sigma = Eigen::VectorXd::Constant(tangent, NAN);
    if (cov.ok) pe.sigma = cov.blocks.at(v.name).diagonal().cwiseMax(0.0).cwiseSqrt();
    pe.unit = v.unit;  // set by the plugin that created the variable (EstimatorGraph::AddVariable checks it)
    if (v.reported_as) v.reported_as(&pe.value, &pe.sigma);
    if (v.name == "T_cam_imu.translation") report.sigma_translation_m = pe.sigma;
    if (v.name == "T_cam_imu.rotation") report.sigma_rotation_rad = pe.sigma;
    if (v.name == "timeshift_cam_imu") report.sigma_timeshift_s = pe.sigma[0];
    report.parameters.push_back(std::move(pe));
  }
  if (!problem->graph().IsFree(d_var)) report.sigma_timeshift_s = 0;  // held: zero uncertainty by assumption
  // Poorly determined parameters (weak excitation): name them, from the covariance.
  if (cov.ok) {
    std::ostringstream weak;
    const double trans_limit = 0.01, rot_limit = 0.5 * M_PI / 180.0, shift_limit = 0.002;
    for (int i = 0; i < 3; ++i) {
      if (report.sigma_translation_m[i] > trans_limit)
        weak << " T_cam_imu translation " << "xyz"[i] << " (sigma " << report.sigma_translation_m[i] * 1e3 << " mm);";
      if (report.sigma_rotation_rad[i] > rot_limit)
        weak << " T_cam_imu rotation about " << "xyz"[i] << " (sigma " << report.sigma_rotation_rad[i] * 180 / M_PI << " deg);";
    }
    if (report.sigma_timeshift_s > shift_limit) weak << " time offset (sigma " << report.sigma_timeshift_s * 1e3 << " ms);";
    if (!weak.str().empty())
      warn("weak excitation: these parameters are poorly determined by this motion:" + weak.str() +
           " record again with more rotation about all axes and more acceleration");
  }

  {
    StageTimer t(&report, cb, "report");
    report.residuals = ResidualStatistics(problem->graph(), &report.evaluated_cost);
  }
  FillRigCameras(*problem, cov, &report);
  FillRigImus(*problem, cov, fit->more_imu_models, &report);
  for (SensorResult& sr : report.sensors) {
    if (const Variable* v = problem->graph().Find(sr.name + ".time_offset")) sr.time_offset_s = *v->data;
    sr.sigma_time_offset_s = VariableSigma(problem->graph(), cov, sr.name + ".time_offset", 1)[0];
  }

  // Output camchain: the input cameras with the result of every calibrated one.
  report.camchain.clear();
  for (size_t i = 0; i < dataset.cameras.size(); ++i) {
    const CameraStream& c = dataset.cameras[i];
    KalibrCamera kc = KalibrCameraOf(c.name, *c.model);
    kc.rostopic = c.rostopic;
    const auto in_rig = std::find(fit->rig.begin(), fit->rig.end(), static_cast<int>(i));
    if (in_rig != fit->rig.end()) {
      const int k = static_cast<int>(in_rig - fit->rig.begin());
      const RigCameraResult& r = report.cameras[k];
      // Refined intrinsics (effect camera-intrinsics) replace the camchain's.
      const EstimatorGraph& g = problem->graph();
      const std::string& prefix = problem->camera_variables(k).camera_prefix;
      if (const Variable* v = g.Find(prefix + "camera.intrinsics"); v && g.IsFree(*v))
        kc.intrinsics.assign(v->data, v->data + v->size);
      if (const Variable* v = g.Find(prefix + "camera.distortion_coeffs"); v && g.IsFree(*v))
        kc.distortion_coeffs.assign(v->data, v->data + v->size);
      kc.T_cam_imu = r.T_cam_imu.Matrix();
      kc.timeshift_cam_imu = r.timeshift_cam_imu_s;
      // Kalibr's T_cn_cnm1 is relative to the camchain's previous camera.
      if (r.has_T_cn_cnm1 && i > 0 && r.previous == dataset.cameras[i - 1].name) kc.T_cn_cnm1 = r.T_cn_cnm1.Matrix();
    }
    report.camchain.push_back(kc);
  }
  report.imu.model = fit->imu_model->KalibrModelName();
  report.imu.imu.noise = dataset.imu.noise;
  const ImuIntrinsics x = fit->imu_model->Intrinsics();
  report.intrinsics = x;
  report.imu.accel_M = x.M_a;
  report.imu.gyro_M = x.M_g;
  report.imu.C_gyro_i = x.C_gyro_i;
  report.imu.gyro_A = x.A;
  report.imu.ry_i = x.r_y;
  report.imu.rz_i = x.r_z;
}

}  // namespace

int CopyEstimate(const EstimatorGraph& from, EstimatorGraph* to) {
  int copied = 0;
  for (Variable& v : to->mutable_variables()) {
    const Variable* w = from.Find(v.name);
    if (!w || w->size != v.size) continue;
    std::copy(w->data, w->data + v.size, v.data);
    ++copied;
  }
  return copied;
}

void ReleaseProblem(FittedCalibration* fit) {
  if (!fit->problem) return;
  fit->covariance = CovarianceResult();  // its factor refers to the graph
  fit->released_estimate.clear();
  for (const Variable& v : fit->problem->graph().variables())
    fit->released_estimate[v.name].assign(v.data, v.data + v.size);
  fit->problem.reset();
}

namespace {

// The streams of sensor plugins (Dataset::sensors) on the fit's pose spline, each with its model
// (its effects: the profile's plain ones the sensor has, and those named for the stream). A plugin's
// error names its library.
void AddSensorStreams(const Dataset& dataset, const Profile& profile, const PluginRegistry& registry,
                      FittedCalibration* fit) {
  fit->sensor_models.clear();
  fit->report.sensors.clear();
  CalibrationProblem& problem = *fit->problem;
  for (const SensorStream& s : dataset.sensors) {
    const std::string origin = registry.Origin(PluginKind::kSensor, s.type);
    try {
      auto model = registry.CreateSensor(s.type);
      const std::vector<std::string> offered = model->effects();
      std::vector<std::string> effects;
      for (const auto& e : profile.model.sensor_effects) {
        const auto [stream, base] = SplitEffectName(e);
        const bool offers = std::find(offered.begin(), offered.end(), base) != offered.end();
        if (offers && (stream.empty() || stream == s.name) &&
            std::find(effects.begin(), effects.end(), base) == effects.end())
          effects.push_back(base);
      }
      SetEffects(profile, effects, model.get());
      model->Configure(s.config);
      SensorResult r;
      r.name = s.name;
      r.type = s.type;
      r.origin = origin;
      r.effects = effects;
      r.fields = s.fields;
      // The fields' common unit, from their "[unit]".
      for (size_t i = 0; i < s.fields.size(); ++i) {
        const size_t a = s.fields[i].rfind('['), b = s.fields[i].rfind(']');
        const std::string unit = a != std::string::npos && b > a ? s.fields[i].substr(a + 1, b - a - 1) : std::string();
        if (i == 0) r.unit = unit;
        else if (unit != r.unit) r.unit.clear();
      }
      r.samples_total = static_cast<int>(s.samples.size());
      // The first stream of its type has the effects' plain names.
      const bool first = s.name == registry.SensorStreamPrefix(s.type) + "0";
      r.samples_used = AddSensorStream(model.get(), s, problem.mutable_pose(), problem.variables().gravity_target,
                                       profile.estimation.timeshift_padding_s, first ? "" : s.name + ".",
                                       &problem.graph());
      if (r.samples_used == 0)
        VICAL_THROW("stream '" << s.name << "' (" << s.config.path << "): none of its " << s.samples.size()
                               << " samples lies inside the IMU's time range");
      fit->report.sensors.push_back(std::move(r));
      fit->sensor_models.push_back(std::move(model));
    } catch (const Error& e) {
      const std::string message = e.what();
      if (origin.empty() || origin == "built-in" || message.find(origin) != std::string::npos) throw;
      VICAL_THROW(origin << ": " << message);
    }
  }
}

}  // namespace

std::unique_ptr<FittedCalibration> BuildCalibration(const Dataset& dataset, const Profile& profile_in,
                                                    const PluginRegistry& registry, const RunCallbacks& cb,
                                                    const FittedCalibration* warm_start) {
  auto fit = std::make_unique<FittedCalibration>();
  fit->profile = ResolveEffects(profile_in, registry);
  const Profile& profile = fit->profile;
  CalibrationReport& report = fit->report;
  auto warn = [&](const std::string& w) {
    report.warnings.push_back(w);
    if (cb.warn) cb.warn(w);
  };
  report.dataset = dataset.source;
  report.imu_model = profile.model.imu_model;
  report.camera_error = profile.model.camera_error;
  if (profile.model.time_offset) report.effects.push_back("time-offset");
  for (const auto& e : profile.model.imu_effects) report.effects.push_back(e);
  for (const auto& e : profile.model.camera_effects) report.effects.push_back(e);
  for (const auto& e : profile.model.sensor_effects) report.effects.push_back(e);

  // The rig's cameras (data.cameras; one camera: data.camera), the first the reference.
  fit->rig = RigCameraIndices(dataset, profile);
  const std::vector<int> clocks = RigClocks(dataset, fit->rig, profile);
  CheckRigCameraEffects(dataset, fit->rig, clocks, profile);
  const int cam_index = fit->rig.front();
  fit->camera_index = cam_index;
  const CameraStream& cam = dataset.cameras[cam_index];
  report.camera = cam.name;
  report.frames_total = static_cast<int>(cam.frames.size());
  {
    StageTimer t(&report, cb, "check");
    CheckDataset(dataset);
  }
  // What loading and screening left out (core/data/screening.h), in every fit's warnings.
  for (const std::string& note : dataset.notes) warn(note);

  fit->imu_model = CreateImuModel(profile, registry);
  fit->camera_error = CreateCameraError(profile, registry);
  // An error that starts from another's optimum (the direct error from the corners', 2017 paper
  // II-H): that calibration first, with the effects of this profile it has (its own initialisation,
  // frame rejection and noise levels), then this one from its estimate, its initial values and
  // the noise levels it found.
  std::unique_ptr<FittedCalibration> start;
  if (!warm_start && !fit->camera_error->starts_from().empty()) {
    Profile sp = profile;
    sp.model.camera_error = fit->camera_error->starts_from();
    const auto offered = registry.CreateCameraError(sp.model.camera_error)->effects();
    sp.model.camera_effects.clear();
    for (const std::string& e : profile.model.camera_effects)
      if (std::find(offered.begin(), offered.end(), SplitEffectName(e).second) != offered.end())
        sp.model.camera_effects.push_back(e);
    start = FitCalibration(dataset, sp, registry, cb);
    if (!start->report.valid) {
      std::string reasons;
      for (const std::string& r : start->report.invalid_reasons) reasons += "; " + r;
      warn("the " + sp.model.camera_error + " calibration the " + profile.model.camera_error +
           " error starts from failed its checks" + reasons);
    }
    fit->profile.estimation.gyro_noise_scale = start->profile.estimation.gyro_noise_scale;
    fit->profile.estimation.accel_noise_scale = start->profile.estimation.accel_noise_scale;
    fit->profile.estimation.imu_noise_scale = start->profile.estimation.imu_noise_scale;
    CalibrationReport::StartFit s;
    s.camera_error = sp.model.camera_error;
    s.T_cam_imu = start->report.T_cam_imu;
    s.timeshift_cam_imu_s = start->report.timeshift_cam_imu_s;
    s.sigma_translation_m = start->report.sigma_translation_m;
    s.sigma_rotation_rad = start->report.sigma_rotation_rad;
    s.sigma_timeshift_s = start->report.sigma_timeshift_s;
    s.wall_s = start->report.total_wall_s;
    report.start_fit = s;
    report.stage_wall_s[sp.model.camera_error + " start"] = s.wall_s;
    // The direct error's cost is piecewise quadratic (the box-filtered texture has kinks where a
    // box's side crosses an edge of the print): below a relative decrease of about 1e-6 its
    // Gauss-Newton steps are noise, and Levenberg-Marquardt was seen to spend 30 iterations
    // rejecting them at the optimum (and report no convergence). Its fits stop there.
    if (fit->camera_error->uses_pixels()) fit->profile.solver.function_tolerance = std::max(fit->profile.solver.function_tolerance, 1e-6);
    warm_start = start.get();
  }
  // A rig's further IMUs (data.imus after the reference), each with its model (model.imus).
  const std::vector<const ImuStream*> more_imus = RigFurtherImus(dataset, profile);
  fit->more_imu_models.clear();
  for (const ImuStream* m : more_imus) fit->more_imu_models.push_back(CreateFurtherImuModel(profile, m->name, registry));

  if (warm_start) {
    // Same initial estimate, so the same spline layout, R_ref and time-offset padding; its warnings
    // were shown when it was made.
    report.init = warm_start->report.init;
    report.cameras = warm_start->report.cameras;
    if (!start) report.start_fit = warm_start->report.start_fit;
    report.imus = warm_start->report.imus;
    fit->init_warnings = warm_start->init_warnings;
    report.warnings.insert(report.warnings.end(), fit->init_warnings.begin(), fit->init_warnings.end());
  } else {
    // The initial T_cam_imu and time offset come from data unless the profile gives them (a
    // T_cam_imu already present in the input camchain is not used as a guess, as in Kalibr).
    // Without the time-offset effect the clocks are taken to agree (offset 0) unless the profile
    // gives the offset.
    InitializerOptions init_options = profile.init;
    if (!profile.model.time_offset && !init_options.timeshift_cam_imu_s) init_options.timeshift_cam_imu_s = 0.0;
    StageTimer t(&report, cb, "initialise");
    auto init_warn = [&](const std::string& w) {
      fit->init_warnings.push_back(w);
      warn(w);
    };
    report.init = Initialize(dataset, cam_index, init_options, init_warn);
    std::vector<InitialEstimate> inits = {report.init};
    report.cameras.assign(fit->rig.size(), RigCameraResult());
    for (size_t k = 1; k < fit->rig.size(); ++k) {
      inits.push_back(InitializeRigCamera(dataset, fit->rig, clocks, k, inits, init_options, init_warn));
      report.cameras[k].init = inits.back();
    }
    report.cameras[0].init = report.init;
    // Each further IMU's mount and clock from its gyroscope against the reference's.
    report.imus.assign(more_imus.size(), RigImuResult());
    for (size_t j = 0; j < more_imus.size(); ++j) {
      const ImuAlignment a = AlignImu(dataset.imu, *more_imus[j], init_options.max_time_offset_s, dataset.source);
      RigImuResult& r = report.imus[j];
      r.init_T_i_b = a.T_i_b;
      r.init_time_offset_s = a.time_offset_s;
      r.init_xcorr_peak = a.xcorr_peak;
      r.init_alignment_rms = a.alignment_rms;
      r.init_gyro_bias = a.gyro_bias + a.T_i_b.R * report.init.gyro_bias;  // a.gyro_bias is relative
      if (a.xcorr_peak < 0.5)
        init_warn("weak correlation between the gyroscopes of '" + more_imus[j]->name + "' and '" + dataset.imu.name +
                  "' (peak " + std::to_string(a.xcorr_peak) + "): its initial time offset may be wrong");
    }
  }
  for (size_t j = 0; j < more_imus.size(); ++j) {
    RigImuResult& r = report.imus.at(j);
    r.name = more_imus[j]->name;
    r.imu_model = fit->more_imu_models[j]->name();
    r.kalibr_model = fit->more_imu_models[j]->KalibrModelName();
    r.effects = fit->more_imu_models[j]->estimated_effects();
    r.noise = more_imus[j]->noise;
    r.samples_total = static_cast<int>(more_imus[j]->samples.size());
  }
  for (size_t k = 0; k < fit->rig.size(); ++k) {
    RigCameraResult& c = report.cameras[k];
    c.name = dataset.cameras[fit->rig[k]].name;
    c.clock = dataset.cameras[fit->rig[clocks[k] >= 0 ? clocks[k] : static_cast<int>(k)]].name;
    c.frames_total = static_cast<int>(dataset.cameras[fit->rig[k]].frames.size());
  }

  {
    StageTimer t(&report, cb, "build");
    std::vector<RigCamera> setups;
    for (size_t k = 0; k < fit->rig.size(); ++k)
      setups.push_back({fit->rig[k], k == 0 ? report.init : report.cameras[k].init, clocks[k]});
    std::vector<RigImu> imus;
    for (size_t j = 0; j < more_imus.size(); ++j) {
      const RigImuResult& r = report.imus[j];
      imus.push_back({more_imus[j], fit->more_imu_models[j].get(), r.init_T_i_b, r.init_time_offset_s, r.init_gyro_bias});
    }
    if (start)
      for (size_t k = 0; k < fit->rig.size(); ++k) {
        const CameraErrorOptions o = profile.estimation.CameraOptions(dataset.cameras[fit->rig[k]].name);
        // What it says is part of the initialisation: a refit from this fit says it again.
        fit->camera_error->Prepare(dataset.cameras[fit->rig[k]], *dataset.target,
                                   start->problem->camera_variables(static_cast<int>(k)), o, [&](const std::string& w) {
                                     fit->init_warnings.push_back(w);
                                     warn(w);
                                   });
      }
    fit->problem = std::make_unique<CalibrationProblem>(dataset, setups, profile.estimation, fit->imu_model.get(),
                                                        fit->camera_error.get(), imus);
    AddSensorStreams(dataset, profile, registry, fit.get());
    if (warm_start && warm_start->problem) {
      CopyEstimate(warm_start->problem->graph(), &fit->problem->graph());
    } else if (warm_start) {
      for (Variable& v : fit->problem->graph().mutable_variables()) {
        const auto it = warm_start->released_estimate.find(v.name);
        if (it != warm_start->released_estimate.end() && static_cast<int>(it->second.size()) == v.size)
          std::copy(it->second.begin(), it->second.end(), v.data);
      }
    }
  }
  report.detection = cam.detection;
  report.channels = dataset.channels;
  report.frames_used = fit->problem->frames_used();
  report.frames_skipped = fit->problem->frames_skipped();
  report.imu_samples_used = fit->problem->imu_samples_used();
  for (size_t j = 0; j < more_imus.size(); ++j) report.imus[j].samples_used = fit->problem->imu_samples_used(static_cast<int>(j) + 1);
  report.pose_knots_held = fit->problem->pose_knots_held();
  report.exclusions.clear();
  for (const DataExclusion& x : dataset.exclusions)
    for (int i : fit->rig)
      if (x.Concerns(dataset.cameras[i].name)) {
        report.exclusions.push_back(x);
        break;
      }
  for (size_t k = 0; k < fit->rig.size(); ++k) {
    RigCameraResult& c = report.cameras[k];
    c.frames_used = fit->problem->frames_used(static_cast<int>(k));
    c.frames_skipped = fit->problem->frames_skipped(static_cast<int>(k));
    if (c.frames_skipped > 0)
      warn(std::to_string(c.frames_skipped) + " frames of '" + c.name +
           "' lie outside the IMU time range (with the time-offset padding) and were not used");
  }
  fit->build_warnings = report.warnings.size();
  return fit;
}

void OptimiseCalibration(const Dataset& dataset, FittedCalibration* fit, const RunCallbacks& cb,
                         const CovarianceResult* covariance_from, bool defer_covariance) {
  CalibrationReport& report = fit->report;
  auto warn = [&](const std::string& w) {
    report.warnings.push_back(w);
    if (cb.warn) cb.warn(w);
  };
  // The exact covariance comes with the solve (its last factorisation, kept where the noise levels
  // are to be estimated from it); a conditional one from the larger model's.
  const bool exact = !defer_covariance && !covariance_from;
  CovarianceResult cov;
  {
    StageTimer t(&report, cb, "optimise");
    report.solver = Solve(&fit->problem->graph(), fit->profile.solver, cb.progress, cb.iteration, exact ? &cov : nullptr,
                          fit->profile.estimation.estimate_noise);
  }
  if (!report.solver.converged)
    warn("the optimiser stopped without converging (" + report.solver.termination + ": " +
         report.solver.message + ")");
  if (defer_covariance) return;
  if (covariance_from) {
    StageTimer t(&report, cb, "covariance");
    cov = ConditionalCovariance(*covariance_from, fit->problem->graph());
  }
  fit->covariance_exact = covariance_from == nullptr;
  FillReport(dataset, fit, cov, cb, warn);
  fit->covariance = std::move(cov);
}

bool CompleteFit(const Dataset& dataset, FittedCalibration* fit, const RunCallbacks& cb, SolverSummary summary,
                 const CovarianceResult* covariance_from, bool keep_factor) {
  CalibrationReport& report = fit->report;
  auto warn = [&](const std::string& w) {
    report.warnings.push_back(w);
    if (cb.warn) cb.warn(w);
  };
  EstimatorGraph& graph = fit->problem->graph();
  CovarianceResult cov;
  {
    StageTimer t(&report, cb, "covariance");
    if (covariance_from) {
      cov = ConditionalCovariance(*covariance_from, graph);
    } else {
      // The exact information at the estimate certifies it: a Gauss-Newton step with it must
      // predict less than the tolerance. Where it does not, iterate on with it and compute the
      // covariance again at the new estimate.
      cov = ComputeCovariance(graph, /*keep_factor=*/true);
      if (!cov.ok) return false;
      const double decrement = cov.factor->NewtonDecrement();
      auto options = FixedInformationOptions::From(fit->profile.solver);
      options.iteration = cb.iteration;
      char buf[200];
      if (decrement > options.function_tolerance * cov.factor->cost()) {
        const SolverSummary more = SolveWithFixedInformation(&graph, *cov.factor, {}, options);
        if (!more.converged) return false;
        summary.iterations += more.iterations;
        summary.final_cost = more.final_cost;
        summary.wall_s += more.wall_s;
        summary.evaluator_s += more.evaluator_s;
        summary.linear_solver_s += more.linear_solver_s;
        std::snprintf(buf, sizeof buf, "; the exact information at that estimate predicted %.3g more, then %s", decrement,
                      more.message.c_str());
        cov = ComputeCovariance(graph, keep_factor);
      } else {
        std::snprintf(buf, sizeof buf, "; the exact information at the estimate predicts %.3g more", decrement);
      }
      summary.message += buf;
      if (!keep_factor) cov.factor.reset();
    }
  }
  const size_t warnings = report.warnings.size();
  const SolverSummary before = report.solver;
  report.solver = summary;
  FillReport(dataset, fit, cov, cb, warn);
  // The estimate came from another graph (a larger model with some effects held neutral): its cost
  // must be this model's cost at the estimate.
  if (std::abs(report.evaluated_cost - summary.final_cost) > 1e-9 * std::max(1.0, summary.final_cost)) {
    report.warnings.resize(warnings);
    report.solver = before;
    return false;
  }
  fit->covariance_exact = covariance_from == nullptr;
  fit->covariance = std::move(cov);
  return true;
}

void SetCovariance(const Dataset& dataset, FittedCalibration* fit, CovarianceResult covariance, bool exact,
                   const RunCallbacks& cb) {
  CalibrationReport& report = fit->report;
  auto warn = [&](const std::string& w) {
    report.warnings.push_back(w);
    if (cb.warn) cb.warn(w);
  };
  fit->covariance_exact = exact;
  FillReport(dataset, fit, covariance, cb, warn);
  fit->covariance = std::move(covariance);
}

void UpdateCovariance(const Dataset& dataset, FittedCalibration* fit, const RunCallbacks& cb) {
  CovarianceResult cov;
  {
    StageTimer t(&fit->report, cb, "covariance");
    cov = ComputeCovariance(fit->problem->graph());
  }
  SetCovariance(dataset, fit, std::move(cov), true, cb);
}

std::vector<FrameResiduals> CornerResidualsByFrame(const Dataset& dataset, const FittedCalibration& fit, int k) {
  const EstimatorGraph& graph = fit.problem->graph();
  const CameraStream& cam = dataset.cameras[fit.problem->camera_index(k)];
  const std::string kind = fit.problem->camera_variables(k).camera_prefix + "reprojection";
  auto residuals = EvaluateResiduals(graph, kind);
  std::vector<FrameResiduals> out;
  for (size_t i = 0; i < graph.factors().size(); ++i) {
    const Factor& f = graph.factors()[i];
    if (f.kind != kind || residuals[i].empty()) continue;
    const auto it = std::lower_bound(cam.frames.begin(), cam.frames.end(), f.t_ns,
                                     [](const CameraFrame& c, int64_t t) { return c.t_ns < t; });
    if (it == cam.frames.end() || it->t_ns != f.t_ns || 2 * it->corners.size() != residuals[i].size()) continue;
    out.push_back({static_cast<int>(it - cam.frames.begin()), std::move(residuals[i])});
  }
  return out;
}

std::vector<RejectedFrame> FramesWithOutlyingResiduals(const Dataset& dataset, const FittedCalibration& fit, double ratio,
                                                       int k) {
  const std::vector<FrameResiduals> frames = CornerResidualsByFrame(dataset, fit, k);
  std::vector<RejectedFrame> out;
  if (frames.size() < 3 || !(ratio > 0)) return out;
  std::vector<double> rms;
  for (const auto& f : frames) {
    double sq = 0;
    for (double v : f.whitened) sq += v * v;
    rms.push_back(std::sqrt(sq / f.whitened.size()));
  }
  std::vector<double> sorted = rms;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  const CameraStream& cam = dataset.cameras[fit.problem->camera_index(k)];
  const double sigma_px = k == 0 ? fit.profile.estimation.camera.sigma_px : fit.profile.estimation.CameraSigmaPx(cam.name);
  const double floor = fit.profile.validation.min_outlier_frame_rms_px / sigma_px;  // whitened
  for (size_t k = 0; k < frames.size(); ++k) {
    if (!(rms[k] > ratio * median) || !(rms[k] > floor)) continue;
    char buf[200];
    std::snprintf(buf, sizeof buf, "residual RMS %.1f times the median frame's (%.3g px against %.3g px)",
                  rms[k] / median, rms[k] * sigma_px, median * sigma_px);
    out.push_back({frames[k].frame_index, cam.frames[frames[k].frame_index].t_ns, "fit", buf});
  }
  return out;
}

std::unique_ptr<FittedCalibration> RefitWithoutOutlyingFrames(const Dataset& dataset, std::unique_ptr<FittedCalibration> fit,
                                                              const PluginRegistry& registry, const RunCallbacks& cb,
                                                              bool defer_covariance) {
  // A copy: `fit` is replaced by each round's refit, which frees the profile it would refer to.
  const ValidationSection v = fit->profile.validation;
  if (v.max_frame_rms_ratio <= 0) return fit;
  const auto t_start = Clock::now();
  std::vector<int> rejected(fit->rig.size(), 0);  // per rig camera
  for (int round = 0; round < v.max_rejection_rounds; ++round) {
    bool any = false;
    for (size_t k = 0; k < fit->rig.size(); ++k) {
      const std::vector<RejectedFrame> outliers =
          FramesWithOutlyingResiduals(dataset, *fit, v.max_frame_rms_ratio, static_cast<int>(k));
      if (outliers.empty()) continue;
      any = true;
      rejected[k] += static_cast<int>(outliers.size());
      // The next fit starts from this one's estimate and initial values, without those frames.
      auto& list = k == 0 ? fit->report.init.rejected_frames : fit->report.cameras[k].init.rejected_frames;
      list.insert(list.end(), outliers.begin(), outliers.end());
    }
    if (!any) break;
    // (The refit's build reports the data's notes and the initialisation's warnings again.)
    ReleaseProblem(fit.get());
    auto next = BuildCalibration(dataset, fit->profile, registry, cb, fit.get());
    OptimiseCalibration(dataset, next.get(), cb, nullptr, defer_covariance);
    fit = std::move(next);
  }
  if (std::any_of(rejected.begin(), rejected.end(), [](int n) { return n > 0; }))
    fit->report.stage_wall_s["refit"] = std::chrono::duration<double>(Clock::now() - t_start).count();
  for (size_t k = 0; k < rejected.size(); ++k) {
    if (rejected[k] == 0) continue;
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%g", v.max_frame_rms_ratio);
    const std::string w = std::to_string(rejected[k]) + " frames of '" + fit->report.cameras[k].name +
                          "' were rejected after the fit: their residuals are far above the others' (more than " +
                          ratio + " times the median frame's RMS); listed in results.json, " +
                          (k == 0 ? std::string("initialization.rejected_frames")
                                  : "cameras." + fit->report.cameras[k].name + ".initialization.rejected_frames");
    fit->report.warnings.push_back(w);
    if (cb.warn) cb.warn(w);
  }
  return fit;
}

double SystematicReprojectionShare(const Dataset& dataset, const FittedCalibration& fit) {
  const CameraStream& cam = dataset.cameras[fit.camera_index];
  constexpr int kCols = 8, kRows = 6;
  std::vector<Eigen::Vector2d> sum(kCols * kRows, Eigen::Vector2d::Zero());
  std::vector<int> count(kCols * kRows, 0);
  double total = 0;
  for (const FrameResiduals& f : CornerResidualsByFrame(dataset, fit)) {
    const auto& corners = cam.frames[f.frame_index].corners;
    for (size_t k = 0; k < corners.size(); ++k) {
      const Eigen::Vector2d& uv = corners[k].uv;
      const int cx = std::clamp(static_cast<int>(uv.x() / cam.model->width() * kCols), 0, kCols - 1);
      const int cy = std::clamp(static_cast<int>(uv.y() / cam.model->height() * kRows), 0, kRows - 1);
      const Eigen::Vector2d e(f.whitened[2 * k], f.whitened[2 * k + 1]);
      sum[cy * kCols + cx] += e;
      ++count[cy * kCols + cx];
      total += e.squaredNorm();
    }
  }
  double systematic = 0;
  for (size_t c = 0; c < sum.size(); ++c)
    if (count[c] > 0) systematic += sum[c].squaredNorm() / count[c];
  return total > 0 ? std::sqrt(systematic / total) : 0;
}

// How far a refinement may move from the calibration it started from, in that one's sigmas.
constexpr double kMaxDepartureFromStartSigmas = 5;

void ValidateCalibration(const Profile& profile, CalibrationReport* r) {
  const ValidationSection& v = profile.validation;
  r->invalid_reasons.clear();
  char buf[400];
  // Against the profile's and imu.yaml's noise: where the sigmas come from the data, the residuals'
  // normalised RMS is 1 by construction and the estimated level's ratio to the assumed one says it.
  auto level = [&](const std::string& kind) -> const CalibrationReport::NoiseLevel* {
    if (!r->noise_levels_used) return nullptr;
    for (const auto& n : r->noise_levels)
      if (n.kind == kind) return &n;
    return nullptr;
  };
  for (const auto& [kind, st] : r->residuals) {
    const auto* n = level(kind);
    const double ratio = n ? st.normalized_rms * n->estimated / n->assumed : st.normalized_rms;
    if (!(ratio > v.max_normalized_rms)) continue;
    std::snprintf(buf, sizeof buf,
                  "%s residuals are %.1f times what the noise model allows (%s %.1f, at most %.1f is "
                  "plausible): the data do not fit the model (wrong point ids, wrong intrinsics, a broken time base) "
                  "or the noise model is far too optimistic",
                  kind.c_str(), ratio, n ? "estimated noise over the profile's" : "normalised RMS", ratio,
                  v.max_normalized_rms);
    r->invalid_reasons.push_back(buf);
  }
  // The corners about the fitted trajectory against about each frame's own pose. Only meaningful
  // where the corner noise model is not far too pessimistic: with a sigma many times the images'
  // noise the IMU outweighs the camera and pulls the trajectory off the corners by design.
  const auto corners = r->residuals.find("reprojection");
  const double image_sigma_px = r->init.pnp_rms_px / std::sqrt(2.0);  // per component
  const auto* corner_level = level("reprojection");
  const double sigma_px = corner_level ? corner_level->estimated : profile.estimation.camera.sigma_px;
  if (corners != r->residuals.end() && image_sigma_px > 0 && sigma_px > 3 * image_sigma_px) {
    std::snprintf(buf, sizeof buf,
                  "the corner noise model (estimation.reprojection_sigma_px %.3g px) is %.1f times the noise the images "
                  "show (%.3g px per component about each frame's PnP pose): the camera is underweighted against the "
                  "IMU, sigmas are too large, and the check of corners against the trajectory was not applied",
                  sigma_px, sigma_px / image_sigma_px, image_sigma_px);
    r->warnings.push_back(buf);
  } else if (corners != r->residuals.end() && r->init.pnp_rms_px > 0 &&
             corners->second.rms > v.max_rms_over_pnp * r->init.pnp_rms_px) {
    std::snprintf(buf, sizeof buf,
                  "the corners fit each frame's own pose (PnP RMS %.3g px, corrected for the 6 pose parameters) far "
                  "better than the trajectory the IMU allows (RMS %.3g px, %.2f times; at most %.2f is plausible): the "
                  "camera intrinsics, the IMU data or their time base do not belong to these images, or the model "
                  "lacks an effect (rolling shutter?)",
                  r->init.pnp_rms_px, corners->second.rms, corners->second.rms / r->init.pnp_rms_px, v.max_rms_over_pnp);
    r->invalid_reasons.push_back(buf);
  }
  const bool correlated = profile.model.time_offset && !profile.init.timeshift_cam_imu_s;
  if (correlated && r->init.xcorr_peak < v.min_xcorr_peak) {
    std::snprintf(buf, sizeof buf,
                  "camera and gyroscope angular rates correlate weakly (peak %.2f, at least %.2f needed): the initial "
                  "time offset (%.4f s) and camera-IMU rotation cannot be trusted",
                  r->init.xcorr_peak, v.min_xcorr_peak, r->init.timeshift_cam_imu_s);
    r->invalid_reasons.push_back(buf);
  }
  // A refinement that starts from another error's optimum (the direct error from the corners')
  // must stay near it: both see the same motion and IMU data, so their estimates differ by less
  // than the starting one's sigma when both fit. Far beyond it the refinement found another
  // minimum (seen once in 30 simulated chunks: 31 mm off with the direct error, the corners 0.7 mm).
  if (r->start_fit) {
    const CalibrationReport::StartFit& s = *r->start_fit;
    const Eigen::Vector3d dt = r->T_cam_imu.t - s.T_cam_imu.t;
    const Eigen::Vector3d drot = LogSO3(Eigen::Matrix3d(s.T_cam_imu.R.transpose() * r->T_cam_imu.R));
    double worst = 0;
    for (int i = 0; i < 3; ++i) {
      if (s.sigma_translation_m[i] > 0) worst = std::max(worst, std::abs(dt[i]) / s.sigma_translation_m[i]);
      if (s.sigma_rotation_rad[i] > 0) worst = std::max(worst, std::abs(drot[i]) / s.sigma_rotation_rad[i]);
    }
    if (s.sigma_timeshift_s > 0)
      worst = std::max(worst, std::abs(r->timeshift_cam_imu_s - s.timeshift_cam_imu_s) / s.sigma_timeshift_s);
    if (worst > kMaxDepartureFromStartSigmas) {
      std::snprintf(buf, sizeof buf,
                    "the %s calibration moved %.1f of the starting %s calibration's sigmas from its result (%.2f mm, "
                    "%.3f deg, %.3f ms; at most %.0f is plausible): it converged to another minimum",
                    r->camera_error.c_str(), worst, s.camera_error.c_str(), dt.norm() * 1e3, drot.norm() * 180 / M_PI,
                    (r->timeshift_cam_imu_s - s.timeshift_cam_imu_s) * 1e3, kMaxDepartureFromStartSigmas);
      r->invalid_reasons.push_back(buf);
    }
  }
  const size_t rejected = r->init.rejected_frames.size();
  const size_t with_pose = rejected + r->init.frame_poses.size();
  if (with_pose > 0 && rejected > v.max_rejected_fraction * with_pose) {
    std::snprintf(buf, sizeof buf, "%zu of the %zu frames with a target pose were rejected (more than %.0f %%)", rejected,
                  with_pose, 100 * v.max_rejected_fraction);
    r->invalid_reasons.push_back(buf);
  }
  r->valid = r->invalid_reasons.empty();
}

// Hutchinson probes for the absorbed degrees of freedom. The estimator's standard deviation is at
// most sqrt(2 tr / probes) (the matrix H^-1 H_k has eigenvalues in [0, 1]): on EuRoC, 15000
// absorbed of 358000 corner components, 6 probes give 0.02 % of the redundancy.
constexpr int kNoiseProbes = 6;

namespace {
// The camera of a rig's further camera's factors of camera error `leaf` ("cam1.reprojection":
// "cam1"); empty for other kinds.
std::string FurtherCameraOfKind(const std::string& kind, const char* leaf = "reprojection") {
  const auto [camera, kind_leaf] = SplitEffectName(kind);  // factor kinds are named as effects are
  return kind_leaf == leaf ? camera : std::string();
}

// The further IMU whose gyroscope or accelerometer factors are of `kind` ("imu1.gyroscope"); null for
// other kinds.
const ImuStream* FurtherImuOfKind(const Dataset& dataset, const std::string& kind) {
  for (const ImuStream& m : dataset.more_imus)
    if (kind == m.name + ".gyroscope" || kind == m.name + ".accelerometer") return &m;
  return nullptr;
}

// The noise level `profile` weights measurement kind `kind` with, and its unit; false for a kind
// without one.
bool AssumedNoise(const Dataset& dataset, const Profile& profile, const std::string& kind, double* sigma,
                  std::string* unit) {
  const ImuNoise& noise = dataset.imu.noise;
  if (kind == "reprojection") *unit = "px", *sigma = profile.estimation.camera.sigma_px;
  else if (kind == "direct") *unit = "levels", *sigma = profile.estimation.camera.direct.sigma_levels;
  else if (const std::string camera = FurtherCameraOfKind(kind); !camera.empty())
    *unit = "px", *sigma = profile.estimation.CameraSigmaPx(camera);
  else if (const std::string camera = FurtherCameraOfKind(kind, "direct"); !camera.empty())
    *unit = "levels", *sigma = profile.estimation.CameraSigmaLevels(camera);
  else if (const ImuStream* imu = FurtherImuOfKind(dataset, kind)) {
    const bool gyro = SplitEffectName(kind).second == "gyroscope";
    *unit = gyro ? "rad/s" : "m/s^2";
    *sigma = (gyro ? imu->noise.gyro_sigma() : imu->noise.accel_sigma()) * profile.estimation.ImuNoiseScale(kind);
  } else if (kind == "gyroscope") *unit = "rad/s", *sigma = noise.gyro_sigma() * profile.estimation.gyro_noise_scale;
  else if (kind == "accelerometer") *unit = "m/s^2", *sigma = noise.accel_sigma() * profile.estimation.accel_noise_scale;
  else return false;
  return true;
}
}  // namespace

std::vector<CalibrationReport::NoiseLevel> EstimateNoiseLevels(const Dataset& dataset, const FittedCalibration& fit) {
  std::vector<CalibrationReport::NoiseLevel> out;
  if (!fit.covariance.ok || !fit.covariance.factor) return out;
  const auto red = ResidualRedundancy(fit.problem->graph(), *fit.covariance.factor, kNoiseProbes, fit.profile.solver.num_threads);
  for (const auto& [kind, k] : red) {
    CalibrationReport::NoiseLevel n;
    n.kind = kind;
    if (!AssumedNoise(dataset, fit.profile, kind, &n.assumed, &n.unit)) continue;
    n.components = k.components;
    n.redundancy = k.components - k.absorbed;
    if (!(n.redundancy > 0)) continue;
    n.estimated = n.assumed * std::sqrt(k.squared_sum / n.redundancy);
    out.push_back(n);
  }
  return out;
}

std::unique_ptr<FittedCalibration> FitWithEstimatedNoise(const Dataset& dataset, std::unique_ptr<FittedCalibration> fit,
                                                         const PluginRegistry& registry, const RunCallbacks& cb,
                                                         const Profile& reported_against) {
  const auto t_start = Clock::now();
  const std::map<std::string, double> first_stages = fit->report.stage_wall_s;  // the fit before re-weighting
  if (fit->covariance.ok && !fit->covariance.factor) {
    // The traces need the factorisation itself.
    StageTimer t(&fit->report, cb, "covariance");
    SetCovariance(dataset, fit.get(), ComputeCovariance(fit->problem->graph(), /*keep_factor=*/true), true, cb);
  }
  std::vector<CalibrationReport::NoiseLevel> levels = EstimateNoiseLevels(dataset, *fit);
  for (int round = 0; round < 3 && !levels.empty(); ++round) {
    bool agree = true;
    Profile p = fit->profile;
    // The rig's further cameras keep their own sigmas when the first camera's changes.
    for (size_t k = 1; k < fit->rig.size(); ++k) {
      const std::string& name = dataset.cameras[fit->rig[k]].name;
      p.estimation.camera_sigma_px[name] = p.estimation.CameraSigmaPx(name);
      p.estimation.camera_sigma_levels[name] = p.estimation.CameraSigmaLevels(name);
    }
    for (const auto& n : levels) {
      const double ratio = n.estimated / n.assumed;
      if (std::abs(ratio - 1) > 0.05) agree = false;
      if (n.kind == "reprojection") p.estimation.camera.sigma_px *= ratio;
      else if (n.kind == "direct") p.estimation.camera.direct.sigma_levels *= ratio;
      else if (const std::string camera = FurtherCameraOfKind(n.kind); !camera.empty())
        p.estimation.camera_sigma_px[camera] *= ratio;
      else if (const std::string camera = FurtherCameraOfKind(n.kind, "direct"); !camera.empty())
        p.estimation.camera_sigma_levels[camera] *= ratio;
      else if (FurtherImuOfKind(dataset, n.kind))
        p.estimation.imu_noise_scale[n.kind] = p.estimation.ImuNoiseScale(n.kind) * ratio;
      else if (n.kind == "gyroscope") p.estimation.gyro_noise_scale *= ratio;
      else if (n.kind == "accelerometer") p.estimation.accel_noise_scale *= ratio;
    }
    if (agree) break;
    // The refit starts at the last estimate and moves by little; its last factorisation is the
    // covariance and the next round's traces.
    // The last fit's graph and factorisation are of no further use: freed before the refit's.
    ReleaseProblem(fit.get());
    auto next = BuildCalibration(dataset, p, registry, cb, fit.get());
    OptimiseCalibration(dataset, next.get(), cb);
    fit = std::move(next);
    levels = EstimateNoiseLevels(dataset, *fit);
  }
  // Reported against the profile's (and imu.yaml's) values: what the data say, and what was assumed.
  for (auto& n : levels) AssumedNoise(dataset, reported_against, n.kind, &n.assumed, &n.unit);
  fit->report.noise_levels = levels;
  fit->report.noise_levels_used = !levels.empty();
  // The stages of the first fit, and the re-weighting (its refits, covariances and traces) as one.
  fit->report.stage_wall_s = first_stages;
  fit->report.stage_wall_s["noise levels"] = std::chrono::duration<double>(Clock::now() - t_start).count();
  return fit;
}

// The direct error's clustered sigmas (DirectErrorOptions::clustered_sigma_window_s) from the exact
// factorisation at the final estimate (the noise levels' fit keeps it; else one more).
void AddClusteredSigmas(FittedCalibration* fit, const RunCallbacks& cb) {
  const Profile& profile = fit->profile;
  const double window_s = profile.estimation.camera.direct.clustered_sigma_window_s;
  if (profile.model.camera_error != "direct" || !(window_s > 0) || !fit->covariance_exact || !fit->covariance.ok) return;
  CalibrationReport& report = fit->report;
  StageTimer t(&report, cb, "clustered covariance");  // its cost: stage_wall_s["clustered covariance"]
  const EstimatorGraph& graph = fit->problem->graph();
  CovarianceResult recomputed;
  if (!fit->covariance.factor) recomputed = ComputeCovariance(graph, /*keep_factor=*/true);
  const CovarianceResult& cov = fit->covariance.factor ? fit->covariance : recomputed;
  if (!cov.ok || !cov.factor) return;
  const ClusteredCovarianceResult c =
      ClusteredCovariance(graph, *cov.factor, std::llround(window_s * 1e9), profile.solver.num_threads);
  for (ParameterEstimate& pe : report.parameters) {
    const auto at = cov.offsets.find(pe.name);
    const Variable* v = graph.Find(pe.name);
    if (at == cov.offsets.end() || !v || cov.tangent_sizes.at(pe.name) != pe.sigma.size()) continue;
    Eigen::VectorXd sigma = c.joint.diagonal().segment(at->second, pe.sigma.size()).cwiseMax(0.0).cwiseSqrt();
    if (v->reported_as) {
      Eigen::VectorXd value = Eigen::Map<const Eigen::VectorXd>(v->data, v->size);
      v->reported_as(&value, &sigma);
    }
    pe.sigma_clustered = sigma;
  }
  report.clustered = {window_s, c.clusters};
}

std::unique_ptr<FittedCalibration> FitCalibration(const Dataset& dataset, const Profile& profile,
                                                  const PluginRegistry& registry, const RunCallbacks& cb,
                                                  const FittedCalibration* warm_start,
                                                  const CovarianceResult* covariance_from) {
  const ScopedStopCheck stop_scope(cb.stop);
  const auto t_start = Clock::now();
  auto fit = BuildCalibration(dataset, profile, registry, cb, warm_start);
  OptimiseCalibration(dataset, fit.get(), cb, covariance_from);
  if (!warm_start) fit = RefitWithoutOutlyingFrames(dataset, std::move(fit), registry, cb);
  if (profile.estimation.estimate_noise && !warm_start) fit = FitWithEstimatedNoise(dataset, std::move(fit), registry, cb, profile);
  AddClusteredSigmas(fit.get(), cb);
  fit->report.reprojection_systematic_share = SystematicReprojectionShare(dataset, *fit);
  if (fit->report.reprojection_systematic_share > profile.validation.warn_systematic_share) {
    char buf[300];
    std::snprintf(buf, sizeof buf,
                  "%.0f %% of the corner residuals' RMS is systematic over the image (the mean residual per region of "
                  "an 8x6 grid; noise alone gives about %.0f %%): the camera intrinsics or distortion may not fit "
                  "these images",
                  100 * fit->report.reprojection_systematic_share,
                  100 * std::sqrt(48.0 / std::max(1, fit->report.residuals["reprojection"].count)));
    fit->report.warnings.push_back(buf);
    if (cb.warn) cb.warn(buf);
  }
  ValidateCalibration(profile, &fit->report);
  CalibrationReport& r = fit->report;
  r.stage_wall_s["load"] = dataset.load_wall_s;
  const CameraStream& cam = dataset.cameras[fit->camera_index];
  if (cam.detection && !cam.detection->from_cache) r.stage_wall_s["detect"] = cam.detection->wall_s;
  r.total_wall_s = dataset.load_wall_s + std::chrono::duration<double>(Clock::now() - t_start).count();
  return fit;
}

CalibrationReport CalibrateDataset(const Dataset& dataset, const Profile& profile,
                                   const PluginRegistry& registry, const RunCallbacks& cb, bool with_plots) {
  std::unique_ptr<FittedCalibration> fit = FitCalibration(dataset, profile, registry, cb);
  if (with_plots) {
    const ResidualAnalysis analysis = AnalyzeResiduals(*fit->problem, dataset.imu);
    fit->report.plots = CalibrationPlots(dataset, *fit, &analysis);
    fit->report.camera_findings = CameraErrorFindingsOf(dataset, *fit);
    for (const ResidualAnalysis::Series& s : analysis.series) {
      if (s.sensor != "gyroscope" && s.sensor != "accelerometer") continue;
      ImuResidualSeries r{s.sensor, s.sigma, s.t_s, {}};
      for (const Eigen::Vector3d& w : s.whitened) r.residual.push_back(s.sigma * w);
      fit->report.imu_residuals.push_back(std::move(r));
    }
    fit->report.frames = MakeFrameLedger(dataset, *fit);
    fit->report.profile_yaml = ProfileToYaml(WithAbsolutePaths(profile));
  }
  return std::move(fit->report);
}

}  // namespace vical

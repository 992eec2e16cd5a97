#include "core/pipeline/profile.h"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <set>

#include "core/io/yaml_util.h"
#include "core/util/error.h"

namespace vical {
namespace {

Pose ReadPose(const YamlDoc& doc, const YAML::Node& n, const std::string& what) {
  if (!n.IsSequence() || n.size() != 4) VICAL_THROW(Where(doc, n) << ": '" << what << "' must be a 4x4 matrix");
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r) {
    const auto row = ReadDoubles(doc, n[r], what, 4);
    for (int c = 0; c < 4; ++c) T(r, c) = row[c];
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    VICAL_THROW(Where(doc, n) << ": '" << what << "' is not a rigid transform (rotation block not orthonormal)");
  return Pose::FromMatrix(T);
}

void EmitPose(YAML::Emitter& out, const Pose& p) {
  const Eigen::Matrix4d T = p.Matrix();
  out << YAML::BeginSeq;
  for (int r = 0; r < 4; ++r) {
    out << YAML::Flow << YAML::BeginSeq;
    for (int c = 0; c < 4; ++c) out << T(r, c);
    out << YAML::EndSeq;
  }
  out << YAML::EndSeq;
}

}  // namespace

void DataSection::Check() const {
  time_window.Check();
  for (size_t i = 0; i < imus.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (imus[i] == imus[j]) VICAL_THROW("data.imus: IMU '" << imus[i] << "' is listed twice");
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].empty()) VICAL_THROW("data.cameras: an empty camera name");
    if (cameras[i] == "all" && cameras.size() > 1) VICAL_THROW("data.cameras: 'all' stands alone");
    for (size_t j = 0; j < i; ++j)
      if (cameras[i] == cameras[j]) VICAL_THROW("data.cameras: camera '" << cameras[i] << "' is listed twice");
  }
}

void ModelSection::Check() const {
  std::set<std::string> seen;
  for (const auto& g : tie_time_offsets) {
    if (g.empty()) VICAL_THROW("model.tie_time_offsets: an empty list");
    for (const auto& name : g) {
      if (name == "all" && (g.size() > 1 || tie_time_offsets.size() > 1))
        VICAL_THROW("model.tie_time_offsets: 'all' stands alone");
      if (!seen.insert(name).second) VICAL_THROW("model.tie_time_offsets: camera '" << name << "' is listed twice");
    }
  }
}

void IngestSection::Check() const {
  if (url.empty()) VICAL_THROW("ingest.url is empty");
  if (!(max_message_mib > 0)) VICAL_THROW("ingest.max_message_mib must be positive, got " << max_message_mib);
  if (duration_s < 0) VICAL_THROW("ingest.duration_s must be >= 0 (0: until stopped), got " << duration_s);
  if (!(estimate_every_s > 0)) VICAL_THROW("ingest.estimate_every_s must be positive, got " << estimate_every_s);
  if (min_data_s < 0 || !(sync_every_s > 0)) VICAL_THROW("ingest.min_data_s must be >= 0 and sync_every_s > 0");
  if (target_sigma_translation_mm < 0 || target_sigma_rotation_deg < 0 || target_sigma_timeshift_ms < 0)
    VICAL_THROW("ingest.target_sigma_* must be >= 0 (0: no target)");
}

void Profile::Check() const {
  if (schema_version != kProfileSchemaVersion)
    VICAL_THROW((path.empty() ? "profile" : path) << ": schema_version " << schema_version
                                                  << " is not supported (this vical reads "
                                                  << kProfileSchemaVersion << ")");
  data.Check();
  model.Check();
  estimation.Check();
  init.Check();
  solver.Check();
  validation.Check();
  screening.Check();
  ingest.Check();
  estimation.camera.direct.Check();
  discovery.Check();
  camera_calibration.Check();
}

void ValidationSection::Check() const {
  if (!(max_normalized_rms > 0)) VICAL_THROW("validation.max_normalized_rms must be positive");
  if (!(min_xcorr_peak >= -1 && min_xcorr_peak <= 1)) VICAL_THROW("validation.min_xcorr_peak must be in [-1, 1]");
  if (!(max_rms_over_pnp > 1)) VICAL_THROW("validation.max_rms_over_pnp must be above 1");
  if (!(warn_systematic_share > 0)) VICAL_THROW("validation.warn_systematic_share must be positive");
  if (!(max_rejected_fraction >= 0 && max_rejected_fraction <= 1))
    VICAL_THROW("validation.max_rejected_fraction must be in [0, 1]");
  if (!(max_frame_rms_ratio == 0 || max_frame_rms_ratio > 1))
    VICAL_THROW("validation.max_frame_rms_ratio must be 0 (off) or above 1");
  if (!(min_outlier_frame_rms_px >= 0)) VICAL_THROW("validation.min_outlier_frame_rms_px must not be negative");
  if (max_rejection_rounds < 0) VICAL_THROW("validation.max_rejection_rounds must not be negative");
}

Profile LoadProfile(const std::string& path) {
  const YamlDoc doc = LoadYamlFile(path);
  Profile p;
  p.path = path;
  const YAML::Node& root = doc.root;
  if (!root.IsMap()) VICAL_THROW(path << ": a profile must be a YAML map");
  RejectUnknownKeys(doc, root, {"schema_version", "data", "model", "estimation", "init", "solver", "validation", "screening", "ingest",
                                "discovery", "camera_calibration", "direct", "plugins"},
                    "the profile");
  p.schema_version = ReadInt(doc, Require(doc, root, "schema_version", "the profile"), "schema_version");
  if (p.schema_version != kProfileSchemaVersion)
    VICAL_THROW(Where(doc, root["schema_version"]) << ": schema_version " << p.schema_version
                                                   << " is not supported (this vical reads "
                                                   << kProfileSchemaVersion << ")");
  const std::string dir = std::filesystem::path(path).parent_path().string();
  // An empty path is "not given" (the default), not the profile's own folder.
  auto resolve = [&](const std::string& rel) {
    const std::filesystem::path q(rel);
    return (rel.empty() || q.is_absolute() || dir.empty()) ? rel : (std::filesystem::path(dir) / q).lexically_normal().string();
  };

  if (const YAML::Node n = root["data"]) {
    RejectUnknownKeys(doc, n, {"source", "path", "camera", "cameras", "imus", "camchain", "imu", "target", "topics",
                               "time_window", "detection_cache", "exclude_frames"},
                      "'data'");
    if (n["source"]) p.data.source = ReadString(doc, n["source"], "data.source");
    if (n["path"]) p.data.path = resolve(ReadString(doc, n["path"], "data.path"));
    if (n["camera"]) p.data.camera = ReadString(doc, n["camera"], "data.camera");
    if (const YAML::Node c = n["cameras"]) {
      if (c.IsScalar()) p.data.cameras = {ReadString(doc, c, "data.cameras")};
      else if (c.IsSequence())
        for (const auto& x : c) p.data.cameras.push_back(ReadString(doc, x, "data.cameras"));
      else VICAL_THROW(Where(doc, c) << ": 'data.cameras' must be a list of camera names or 'all'");
      if (p.data.cameras.empty()) VICAL_THROW(Where(doc, c) << ": 'data.cameras' is empty");
      if (n["camera"] && p.data.cameras.front() != "all" && p.data.cameras.front() != p.data.camera)
        VICAL_THROW(Where(doc, c) << ": data.camera ('" << p.data.camera << "') is not the first of data.cameras ('"
                                  << p.data.cameras.front() << "'); give one of them");
      if (p.data.cameras.front() != "all") p.data.camera = p.data.cameras.front();
      try {
        p.data.Check();
      } catch (const Error& e) {
        VICAL_THROW(Where(doc, c) << ": " << e.what());
      }
    }
    if (const YAML::Node m = n["imus"]) {
      if (!m.IsSequence() || m.size() == 0) VICAL_THROW(Where(doc, m) << ": 'data.imus' must be a list of IMU names");
      for (const auto& x : m) p.data.imus.push_back(ReadString(doc, x, "data.imus"));
      try {
        p.data.Check();
      } catch (const Error& e) {
        VICAL_THROW(Where(doc, m) << ": " << e.what());
      }
    }
    if (n["camchain"]) p.data.camchain = resolve(ReadString(doc, n["camchain"], "data.camchain"));
    if (n["imu"]) p.data.imu = resolve(ReadString(doc, n["imu"], "data.imu"));
    if (n["target"]) p.data.target = resolve(ReadString(doc, n["target"], "data.target"));
    if (n["detection_cache"])
      p.data.detection_cache = resolve(ReadString(doc, n["detection_cache"], "data.detection_cache"));
    if (const YAML::Node t = n["topics"]) {
      if (!t.IsMap()) VICAL_THROW(Where(doc, t) << ": 'data.topics' must map sensor names to topics (imu0: /imu0)");
      for (const auto& kv : t)
        p.data.topics[KeyOf(doc, kv.first)] = ReadString(doc, kv.second, "data.topics." + KeyOf(doc, kv.first));
    }
    if (const YAML::Node x = n["exclude_frames"]) {
      if (!x.IsMap())
        VICAL_THROW(Where(doc, x) << ": 'data.exclude_frames' must map camera names to lists of frame timestamps [ns] "
                                     "(cam0: [1403636580863555584])");
      for (const auto& kv : x) {
        const std::string camera = KeyOf(doc, kv.first), what = "data.exclude_frames." + camera;
        if (!kv.second.IsSequence()) VICAL_THROW(Where(doc, kv.second) << ": '" << what << "' must be a list of timestamps [ns]");
        std::vector<int64_t>& list = p.data.exclude_frames[camera];
        for (const auto& t : kv.second) {
          const std::string text = ReadString(doc, t, what);
          size_t used = 0;
          long long v = 0;
          try {
            v = std::stoll(text, &used);
          } catch (const std::exception&) {
            used = 0;
          }
          if (used != text.size() || text.empty())
            VICAL_THROW(Where(doc, t) << ": '" << what << "': '" << text << "' is not a timestamp in integer nanoseconds");
          list.push_back(v);
        }
      }
    }
    if (const YAML::Node w = n["time_window"]) {
      const auto v = ReadDoubles(doc, w, "data.time_window", 2);
      p.data.time_window.from_s = v[0];
      p.data.time_window.to_s = v[1];
      try {
        p.data.time_window.Check();
      } catch (const Error& e) {
        VICAL_THROW(Where(doc, w) << ": data.time_window: " << e.what());
      }
    }
  }
  if (const YAML::Node n = root["model"]) {
    RejectUnknownKeys(doc, n, {"imu_model", "camera_error", "effects", "tie_time_offsets", "imus"}, "'model'");
    if (const YAML::Node m = n["imus"]) {
      // imu1: {imu_model: size-effect, effects: [accel-axis-displacement]}
      if (!m.IsMap()) VICAL_THROW(Where(doc, m) << ": 'model.imus' must map IMU names to {imu_model, effects}");
      for (const auto& kv : m) {
        const std::string name = KeyOf(doc, kv.first);
        const std::string what = "model.imus." + name;
        RejectUnknownKeys(doc, kv.second, {"imu_model", "effects"}, "'" + what + "'");
        ModelSection::FurtherImuModel x;
        if (kv.second["imu_model"]) x.imu_model = ReadString(doc, kv.second["imu_model"], what + ".imu_model");
        if (const YAML::Node e = kv.second["effects"]) {
          if (!e.IsSequence()) VICAL_THROW(Where(doc, e) << ": '" << what << ".effects' must be a list of effect names");
          for (const auto& y : e) x.effects.push_back(ReadString(doc, y, what + ".effects"));
        }
        p.model.imus[name] = x;
      }
    }
    if (const YAML::Node t = n["tie_time_offsets"]) {
      // [[cam0, cam1], [cam2, cam3]], one list [cam0, cam1], or 'all'.
      p.model.tie_where = Where(doc, t);
      auto group = [&](const YAML::Node& g) {
        std::vector<std::string> names;
        if (g.IsScalar()) names.push_back(ReadString(doc, g, "model.tie_time_offsets"));
        else
          for (const auto& x : g) names.push_back(ReadString(doc, x, "model.tie_time_offsets"));
        return names;
      };
      if (t.IsScalar()) {
        p.model.tie_time_offsets.push_back(group(t));
      } else if (t.IsSequence() && t.size() > 0 && t[0].IsSequence()) {
        for (const auto& g : t) {
          if (!g.IsSequence()) VICAL_THROW(Where(doc, g) << ": 'model.tie_time_offsets' mixes lists and names");
          p.model.tie_time_offsets.push_back(group(g));
        }
      } else if (t.IsSequence()) {
        p.model.tie_time_offsets.push_back(group(t));
      } else {
        VICAL_THROW(Where(doc, t) << ": 'model.tie_time_offsets' must be 'all', a list of camera names or a list of such lists");
      }
      try {
        p.model.Check();
      } catch (const Error& e) {
        VICAL_THROW(Where(doc, t) << ": " << e.what());
      }
    }
    if (n["imu_model"]) p.model.imu_model = ReadString(doc, n["imu_model"], "model.imu_model");
    if (n["camera_error"]) p.model.camera_error = ReadString(doc, n["camera_error"], "model.camera_error");
    if (const YAML::Node e = n["effects"]) {
      if (!e.IsSequence()) VICAL_THROW(Where(doc, e) << ": 'model.effects' must be a list of effect names");
      p.model.time_offset = false;
      p.model.effects_where = Where(doc, e);
      for (const auto& x : e) {
        const std::string name = ReadString(doc, x, "model.effects");
        if (name == "time-offset") {
          p.model.time_offset = true;
        } else {
          p.model.imu_effects.push_back(name);  // checked against the IMU model when it is created
        }
      }
    }
  }
  p.estimation.estimate_timeshift = p.model.time_offset;
  if (const YAML::Node n = root["estimation"]) {
    RejectUnknownKeys(doc, n, {"pose_spline", "bias_spline", "timeshift_padding_s", "reprojection_sigma_px", "fixed",
                               "estimate_noise"},
                      "'estimation'");
    auto spline = [&](const char* key, int* order, double* rate) {
      if (const YAML::Node s = n[key]) {
        RejectUnknownKeys(doc, s, {"order", "knots_per_second"}, std::string("'estimation.") + key + "'");
        if (s["order"]) *order = ReadInt(doc, s["order"], std::string(key) + ".order");
        if (s["knots_per_second"]) *rate = ReadDouble(doc, s["knots_per_second"], std::string(key) + ".knots_per_second");
      }
    };
    spline("pose_spline", &p.estimation.pose_spline_order, &p.estimation.pose_knots_per_second);
    spline("bias_spline", &p.estimation.bias_spline_order, &p.estimation.bias_knots_per_second);
    if (n["timeshift_padding_s"]) p.estimation.timeshift_padding_s = ReadDouble(doc, n["timeshift_padding_s"], "timeshift_padding_s");
    if (n["reprojection_sigma_px"]) p.estimation.camera.sigma_px = ReadDouble(doc, n["reprojection_sigma_px"], "reprojection_sigma_px");
    if (n["estimate_noise"]) p.estimation.estimate_noise = ReadBool(doc, n["estimate_noise"], "estimation.estimate_noise");
    if (const YAML::Node f = n["fixed"]) {
      if (!f.IsSequence()) VICAL_THROW(Where(doc, f) << ": 'estimation.fixed' must be a list of variable groups");
      const std::vector<std::string> groups = {"T_cam_imu.rotation", "T_cam_imu.translation", "timeshift_cam_imu",
                                               "gravity_target", "gyro_bias", "accel_bias"};
      for (const auto& x : f) {
        const std::string g = ReadString(doc, x, "estimation.fixed");
        if (std::find(groups.begin(), groups.end(), g) == groups.end()) {
          std::string known;
          for (const auto& k : groups) known += (known.empty() ? "" : ", ") + k;
          VICAL_THROW(Where(doc, x) << ": unknown variable group '" << g << "' in estimation.fixed (valid: " << known << ")");
        }
        p.estimation.fixed_groups.insert(g);
      }
    }
    try {
      p.estimation.Check();
    } catch (const Error& e) {
      VICAL_THROW(Where(doc, n) << ": estimation: " << e.what());
    }
  }
  if (const YAML::Node n = root["init"]) {
    RejectUnknownKeys(doc, n, {"T_cam_imu", "timeshift_cam_imu", "max_time_offset_s", "min_corners", "max_pnp_rms_px", "gravity_magnitude",
                               "consistency_window_s", "consistency_margin_deg", "min_segment_frames",
                               "max_gravity_disagreement_deg"},
                      "'init'");
    if (n["consistency_window_s"]) p.init.consistency_window_s = ReadDouble(doc, n["consistency_window_s"], "init.consistency_window_s");
    if (n["consistency_margin_deg"]) p.init.consistency_margin_deg = ReadDouble(doc, n["consistency_margin_deg"], "init.consistency_margin_deg");
    if (n["min_segment_frames"]) p.init.min_segment_frames = ReadInt(doc, n["min_segment_frames"], "init.min_segment_frames");
    if (n["max_gravity_disagreement_deg"])
      p.init.max_gravity_disagreement_deg = ReadDouble(doc, n["max_gravity_disagreement_deg"], "init.max_gravity_disagreement_deg");
    if (n["T_cam_imu"]) p.init.T_cam_imu = ReadPose(doc, n["T_cam_imu"], "init.T_cam_imu");
    if (n["timeshift_cam_imu"]) p.init.timeshift_cam_imu_s = ReadDouble(doc, n["timeshift_cam_imu"], "init.timeshift_cam_imu");
    if (n["max_time_offset_s"]) p.init.max_time_offset_s = ReadDouble(doc, n["max_time_offset_s"], "init.max_time_offset_s");
    if (n["min_corners"]) p.init.min_corners = ReadInt(doc, n["min_corners"], "init.min_corners");
    if (n["max_pnp_rms_px"]) p.init.max_pnp_rms_px = ReadDouble(doc, n["max_pnp_rms_px"], "init.max_pnp_rms_px");
    if (n["gravity_magnitude"]) p.init.gravity_magnitude = ReadDouble(doc, n["gravity_magnitude"], "init.gravity_magnitude");
  }
  if (const YAML::Node n = root["solver"]) {
    RejectUnknownKeys(doc, n, {"max_iterations", "num_threads", "function_tolerance", "gradient_tolerance",
                               "parameter_tolerance", "verbose", "backend"},
                      "'solver'");
    if (n["backend"]) {
      const std::string b = ReadString(doc, n["backend"], "solver.backend");
      if (b == "normal-equations") p.solver.backend = SolverBackend::kNormalEquations;
      else if (b == "ceres") p.solver.backend = SolverBackend::kCeres;
      else VICAL_THROW(Where(doc, n["backend"]) << ": solver.backend '" << b << "' is not one of: normal-equations, ceres");
    }
    if (n["max_iterations"]) p.solver.max_iterations = ReadInt(doc, n["max_iterations"], "solver.max_iterations");
    if (n["num_threads"]) p.solver.num_threads = ReadInt(doc, n["num_threads"], "solver.num_threads");
    if (n["function_tolerance"]) p.solver.function_tolerance = ReadDouble(doc, n["function_tolerance"], "solver.function_tolerance");
    if (n["gradient_tolerance"]) p.solver.gradient_tolerance = ReadDouble(doc, n["gradient_tolerance"], "solver.gradient_tolerance");
    if (n["parameter_tolerance"]) p.solver.parameter_tolerance = ReadDouble(doc, n["parameter_tolerance"], "solver.parameter_tolerance");
    if (n["verbose"]) p.solver.verbose = ReadBool(doc, n["verbose"], "solver.verbose");
  }
  if (const YAML::Node n = root["validation"]) {
    RejectUnknownKeys(doc, n, {"max_normalized_rms", "min_xcorr_peak", "max_rejected_fraction", "max_frame_rms_ratio",
                               "max_rejection_rounds", "max_rms_over_pnp", "warn_systematic_share",
                               "min_outlier_frame_rms_px"},
                      "'validation'");
    ValidationSection& v = p.validation;
    if (n["max_normalized_rms"]) v.max_normalized_rms = ReadDouble(doc, n["max_normalized_rms"], "validation.max_normalized_rms");
    if (n["min_xcorr_peak"]) v.min_xcorr_peak = ReadDouble(doc, n["min_xcorr_peak"], "validation.min_xcorr_peak");
    if (n["max_rejected_fraction"]) v.max_rejected_fraction = ReadDouble(doc, n["max_rejected_fraction"], "validation.max_rejected_fraction");
    if (n["max_frame_rms_ratio"]) v.max_frame_rms_ratio = ReadDouble(doc, n["max_frame_rms_ratio"], "validation.max_frame_rms_ratio");
    if (n["min_outlier_frame_rms_px"])
      v.min_outlier_frame_rms_px = ReadDouble(doc, n["min_outlier_frame_rms_px"], "validation.min_outlier_frame_rms_px");
    if (n["warn_systematic_share"]) v.warn_systematic_share = ReadDouble(doc, n["warn_systematic_share"], "validation.warn_systematic_share");
    if (n["max_rms_over_pnp"]) v.max_rms_over_pnp = ReadDouble(doc, n["max_rms_over_pnp"], "validation.max_rms_over_pnp");
    if (n["max_rejection_rounds"]) v.max_rejection_rounds = ReadInt(doc, n["max_rejection_rounds"], "validation.max_rejection_rounds");
    try {
      v.Check();
    } catch (const Error& e) {
      VICAL_THROW(Where(doc, n) << ": " << e.what());
    }
  }
  if (const YAML::Node n = root["screening"]) {
    ScreeningOptions& o = p.screening;
    const std::vector<std::pair<const char*, double*>> numbers = {
        {"block_s", &o.block_s}, {"quiet_sigmas", &o.quiet_sigmas}, {"still_px", &o.still_px},
        {"min_rest_s", &o.min_rest_s}, {"rest_keep_s", &o.rest_keep_s}, {"max_target_gap_s", &o.max_target_gap_s},
        {"gap_keep_s", &o.gap_keep_s}, {"gyroscope_range", &o.gyroscope_range},
        {"accelerometer_range", &o.accelerometer_range}, {"saturation_fraction", &o.saturation_fraction},
        {"saturation_margin_s", &o.saturation_margin_s}};
    std::vector<std::string> keys = {"enabled", "min_corners"};
    for (const auto& [key, field] : numbers) keys.push_back(key);
    RejectUnknownKeys(doc, n, keys, "'screening'");
    if (n["enabled"]) o.enabled = ReadBool(doc, n["enabled"], "screening.enabled");
    if (n["min_corners"]) o.min_corners = ReadInt(doc, n["min_corners"], "screening.min_corners");
    for (const auto& [key, field] : numbers)
      if (n[key]) *field = ReadDouble(doc, n[key], std::string("screening.") + key);
    try {
      o.Check();
    } catch (const Error& e) {
      VICAL_THROW(Where(doc, n) << ": " << e.what());
    }
  }
  if (const YAML::Node n = root["camera_calibration"]) {
    CameraCalibrationOptions& o = p.camera_calibration;
    RejectUnknownKeys(doc, n, {"min_corners", "sync_tolerance_s", "max_init_rms_px", "outlier_p", "initial_sigma_px"},
                      "'camera_calibration'");
    if (n["min_corners"]) o.min_corners = ReadInt(doc, n["min_corners"], "camera_calibration.min_corners");
    for (const auto& [key, field] : {std::pair<const char*, double*>{"sync_tolerance_s", &o.sync_tolerance_s},
                                     {"max_init_rms_px", &o.max_init_rms_px}, {"outlier_p", &o.outlier_p},
                                     {"initial_sigma_px", &o.initial_sigma_px}})
      if (n[key]) *field = ReadDouble(doc, n[key], std::string("camera_calibration.") + key);
    try {
      o.Check();
    } catch (const Error& e) {
      VICAL_THROW(Where(doc, n) << ": " << e.what());
    }
  }
  if (const YAML::Node n = root["direct"]) {
    DirectErrorOptions& o = p.estimation.camera.direct;
    RejectUnknownKeys(doc, n, {"psf_size", "psf_step_px", "blur_poses", "sigma_levels", "huber_sigmas", "exposure_time_s",
                               "exposure_max_s", "psf", "psf_sigma_px", "static_max_speed_px_s", "max_static_frames",
                               "max_view_angle_deg", "gradient_threshold", "margin_px", "saturation", "hull_growth", "max_pixels",
                               "psf_signed", "response_gamma", "clustered_sigma_window_s"},
                      "'direct'");
    for (const auto& [key, field] : {std::pair<const char*, int*>{"psf_size", &o.psf_size}, {"blur_poses", &o.blur_poses},
                                     {"max_static_frames", &o.max_static_frames}, {"margin_px", &o.capture.margin_px},
                                     {"max_pixels", &o.capture.max_pixels}})
      if (n[key]) *field = ReadInt(doc, n[key], std::string("direct.") + key);
    for (const auto& [key, field] :
         {std::pair<const char*, double*>{"psf_step_px", &o.psf_step_px}, {"sigma_levels", &o.sigma_levels},
          {"huber_sigmas", &o.huber_sigmas}, {"exposure_time_s", &o.exposure_time_s},
          {"exposure_max_s", &o.exposure_max_s}, {"psf_sigma_px", &o.psf_sigma_px}, {"response_gamma", &o.response_gamma},
          {"static_max_speed_px_s", &o.static_max_speed_px_s}, {"max_view_angle_deg", &o.max_view_angle_deg},
          {"clustered_sigma_window_s", &o.clustered_sigma_window_s}, {"gradient_threshold", &o.capture.gradient_threshold},
          {"saturation", &o.capture.saturation}, {"hull_growth", &o.capture.hull_growth}})
      if (n[key]) *field = ReadDouble(doc, n[key], std::string("direct.") + key);
    if (n["psf"]) o.psf = ReadDoubles(doc, n["psf"], "direct.psf");
    if (n["psf_signed"]) o.psf_signed = ReadBool(doc, n["psf_signed"], "direct.psf_signed");
    try {
      o.Check();
    } catch (const Error& e) {
      VICAL_THROW(Where(doc, n) << ": " << e.what());
    }
  }
  if (const YAML::Node n = root["ingest"]) {
    RejectUnknownKeys(doc, n, {"url", "max_message_mib", "duration_s", "estimate_every_s", "min_data_s", "sync_every_s",
                               "target_sigma_translation_mm", "target_sigma_rotation_deg", "target_sigma_timeshift_ms"},
                      "'ingest'");
    IngestSection& g = p.ingest;
    if (n["url"]) g.url = ReadString(doc, n["url"], "ingest.url");
    for (const auto& [key, field] : {std::pair<const char*, double*>{"max_message_mib", &g.max_message_mib},
                                     {"duration_s", &g.duration_s}, {"estimate_every_s", &g.estimate_every_s},
                                     {"min_data_s", &g.min_data_s}, {"sync_every_s", &g.sync_every_s},
                                     {"target_sigma_translation_mm", &g.target_sigma_translation_mm},
                                     {"target_sigma_rotation_deg", &g.target_sigma_rotation_deg},
                                     {"target_sigma_timeshift_ms", &g.target_sigma_timeshift_ms}})
      if (n[key]) *field = ReadDouble(doc, n[key], std::string("ingest.") + key);
    try {
      g.Check();
    } catch (const Error& e) {
      VICAL_THROW(Where(doc, n) << ": " << e.what());
    }
  }
  if (const YAML::Node n = root["discovery"]) {
    RejectUnknownKeys(doc, n, {"alpha", "min_relative_gain", "max_steps", "refit_function_tolerance", "candidates",
                               "max_relative_inconsistency", "max_tries_per_step", "ambiguous_overlap"},
                      "'discovery'");
    DiscoveryOptions& o = p.discovery;
    for (const auto& [key, field] : {std::pair<const char*, double*>{"alpha", &o.alpha},
                                     {"min_relative_gain", &o.min_relative_gain},
                                     {"refit_function_tolerance", &o.refit_function_tolerance},
                                     {"max_relative_inconsistency", &o.max_relative_inconsistency},
                                     {"ambiguous_overlap", &o.ambiguous_overlap}})
      if (n[key]) *field = ReadDouble(doc, n[key], std::string("discovery.") + key);
    if (n["max_steps"]) o.max_steps = ReadInt(doc, n["max_steps"], "discovery.max_steps");
    if (n["max_tries_per_step"]) o.max_tries_per_step = ReadInt(doc, n["max_tries_per_step"], "discovery.max_tries_per_step");
    if (const YAML::Node c = n["candidates"]) {
      if (!c.IsSequence()) VICAL_THROW(Where(doc, c) << ": 'discovery.candidates' must be a list of effect names");
      for (const auto& x : c) o.candidates.push_back(ReadString(doc, x, "discovery.candidates"));
    }
    try {
      o.Check();
    } catch (const Error& e) {
      VICAL_THROW(Where(doc, n) << ": " << e.what());
    }
  }
  if (const YAML::Node n = root["plugins"]) {
    RejectUnknownKeys(doc, n, {"path"}, "'plugins'");
    if (const YAML::Node pp = n["path"]) {
      if (!pp.IsSequence()) VICAL_THROW(Where(doc, pp) << ": 'plugins.path' must be a list of directories");
      for (const auto& x : pp) p.plugin_path.push_back(resolve(ReadString(doc, x, "plugins.path")));
    }
  }
  try {
    p.Check();
  } catch (const Error& e) {
    VICAL_THROW(path << ": " << e.what());
  }
  return p;
}

std::string ProfileToYaml(const Profile& p) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "schema_version" << YAML::Value << p.schema_version;
  out << YAML::Key << "data" << YAML::Value << YAML::BeginMap << YAML::Key << "source" << YAML::Value
      << p.data.source << YAML::Key << "path" << YAML::Value << p.data.path << YAML::Key << "camera"
      << YAML::Value << p.data.camera;
  if (!p.data.cameras.empty()) {
    out << YAML::Key << "cameras" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& c : p.data.cameras) out << c;
    out << YAML::EndSeq;
  }
  if (!p.data.imus.empty()) {
    out << YAML::Key << "imus" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& c : p.data.imus) out << c;
    out << YAML::EndSeq;
  }
  for (const auto& [key, value] : {std::pair<const char*, const std::string*>{"camchain", &p.data.camchain},
                                   {"imu", &p.data.imu}, {"target", &p.data.target},
                                   {"detection_cache", &p.data.detection_cache}})
    if (!value->empty()) out << YAML::Key << key << YAML::Value << *value;
  if (!p.data.topics.empty()) {
    out << YAML::Key << "topics" << YAML::Value << YAML::BeginMap;
    for (const auto& [sensor, topic] : p.data.topics) out << YAML::Key << sensor << YAML::Value << topic;
    out << YAML::EndMap;
  }
  if (!p.data.exclude_frames.empty()) {
    out << YAML::Key << "exclude_frames" << YAML::Value << YAML::BeginMap;
    for (const auto& [camera, list] : p.data.exclude_frames) {
      out << YAML::Key << camera << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (int64_t t : list) out << t;
      out << YAML::EndSeq;
    }
    out << YAML::EndMap;
  }
  if (!p.data.time_window.all())
    out << YAML::Key << "time_window" << YAML::Value << YAML::Flow << YAML::BeginSeq << p.data.time_window.from_s
        << p.data.time_window.to_s << YAML::EndSeq;
  out << YAML::EndMap;
  out << YAML::Key << "model" << YAML::Value << YAML::BeginMap << YAML::Key << "imu_model" << YAML::Value
      << p.model.imu_model << YAML::Key << "camera_error" << YAML::Value << p.model.camera_error
      << YAML::Key << "effects" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  if (p.model.time_offset) out << "time-offset";
  for (const auto& e : p.model.imu_effects) out << e;
  for (const auto& e : p.model.camera_effects) out << e;
  out << YAML::EndSeq;
  if (!p.model.tie_time_offsets.empty()) {
    out << YAML::Key << "tie_time_offsets" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& g : p.model.tie_time_offsets) {
      out << YAML::Flow << YAML::BeginSeq;
      for (const auto& c : g) out << c;
      out << YAML::EndSeq;
    }
    out << YAML::EndSeq;
  }
  if (!p.model.imus.empty()) {
    out << YAML::Key << "imus" << YAML::Value << YAML::BeginMap;
    for (const auto& [name, m] : p.model.imus) {
      out << YAML::Key << name << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "imu_model" << YAML::Value
          << m.imu_model << YAML::Key << "effects" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (const auto& e : m.effects) out << e;
      out << YAML::EndSeq << YAML::EndMap;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  const auto& e = p.estimation;
  out << YAML::Key << "estimation" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "pose_spline" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "order"
      << YAML::Value << e.pose_spline_order << YAML::Key << "knots_per_second" << YAML::Value
      << e.pose_knots_per_second << YAML::EndMap;
  out << YAML::Key << "bias_spline" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "order"
      << YAML::Value << e.bias_spline_order << YAML::Key << "knots_per_second" << YAML::Value
      << e.bias_knots_per_second << YAML::EndMap;
  out << YAML::Key << "timeshift_padding_s" << YAML::Value << e.timeshift_padding_s;
  out << YAML::Key << "reprojection_sigma_px" << YAML::Value << e.camera.sigma_px;
  out << YAML::Key << "estimate_noise" << YAML::Value << e.estimate_noise;
  out << YAML::Key << "fixed" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& g : e.fixed_groups) out << g;
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::Key << "init" << YAML::Value << YAML::BeginMap;
  if (p.init.T_cam_imu) {
    out << YAML::Key << "T_cam_imu" << YAML::Value;
    EmitPose(out, *p.init.T_cam_imu);
  }
  if (p.init.timeshift_cam_imu_s) out << YAML::Key << "timeshift_cam_imu" << YAML::Value << *p.init.timeshift_cam_imu_s;
  out << YAML::Key << "max_time_offset_s" << YAML::Value << p.init.max_time_offset_s;
  out << YAML::Key << "min_corners" << YAML::Value << p.init.min_corners;
  out << YAML::Key << "max_pnp_rms_px" << YAML::Value << p.init.max_pnp_rms_px;
  out << YAML::Key << "gravity_magnitude" << YAML::Value << p.init.gravity_magnitude;
  out << YAML::Key << "consistency_window_s" << YAML::Value << p.init.consistency_window_s;
  out << YAML::Key << "consistency_margin_deg" << YAML::Value << p.init.consistency_margin_deg;
  out << YAML::Key << "min_segment_frames" << YAML::Value << p.init.min_segment_frames;
  out << YAML::Key << "max_gravity_disagreement_deg" << YAML::Value << p.init.max_gravity_disagreement_deg;
  out << YAML::EndMap;
  out << YAML::Key << "solver" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "backend" << YAML::Value
      << (p.solver.backend == SolverBackend::kCeres ? "ceres" : "normal-equations");
  out << YAML::Key << "max_iterations" << YAML::Value << p.solver.max_iterations;
  out << YAML::Key << "num_threads" << YAML::Value << p.solver.num_threads;
  out << YAML::Key << "function_tolerance" << YAML::Value << p.solver.function_tolerance;
  out << YAML::Key << "gradient_tolerance" << YAML::Value << p.solver.gradient_tolerance;
  out << YAML::Key << "parameter_tolerance" << YAML::Value << p.solver.parameter_tolerance;
  out << YAML::Key << "verbose" << YAML::Value << p.solver.verbose;
  out << YAML::EndMap;
  const ValidationSection& v = p.validation;
  out << YAML::Key << "validation" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "max_normalized_rms" << YAML::Value << v.max_normalized_rms;
  out << YAML::Key << "min_xcorr_peak" << YAML::Value << v.min_xcorr_peak;
  out << YAML::Key << "max_rejected_fraction" << YAML::Value << v.max_rejected_fraction;
  out << YAML::Key << "max_frame_rms_ratio" << YAML::Value << v.max_frame_rms_ratio;
  out << YAML::Key << "max_rejection_rounds" << YAML::Value << v.max_rejection_rounds;
  out << YAML::Key << "min_outlier_frame_rms_px" << YAML::Value << v.min_outlier_frame_rms_px;
  out << YAML::Key << "max_rms_over_pnp" << YAML::Value << v.max_rms_over_pnp;
  out << YAML::Key << "warn_systematic_share" << YAML::Value << v.warn_systematic_share;
  out << YAML::EndMap;
  const CameraCalibrationOptions& cc = p.camera_calibration;
  out << YAML::Key << "camera_calibration" << YAML::Value << YAML::BeginMap << YAML::Key << "min_corners" << YAML::Value
      << cc.min_corners << YAML::Key << "sync_tolerance_s" << YAML::Value << cc.sync_tolerance_s << YAML::Key
      << "max_init_rms_px" << YAML::Value << cc.max_init_rms_px << YAML::Key << "outlier_p" << YAML::Value << cc.outlier_p
      << YAML::Key << "initial_sigma_px" << YAML::Value << cc.initial_sigma_px << YAML::EndMap;
  const ScreeningOptions& sc = p.screening;
  out << YAML::Key << "screening" << YAML::Value << YAML::BeginMap << YAML::Key << "enabled" << YAML::Value << sc.enabled
      << YAML::Key << "min_corners" << YAML::Value << sc.min_corners;
  for (const auto& [key, value] : {std::pair<const char*, double>{"block_s", sc.block_s}, {"quiet_sigmas", sc.quiet_sigmas},
                                   {"still_px", sc.still_px}, {"min_rest_s", sc.min_rest_s},
                                   {"rest_keep_s", sc.rest_keep_s}, {"max_target_gap_s", sc.max_target_gap_s},
                                   {"gap_keep_s", sc.gap_keep_s}, {"gyroscope_range", sc.gyroscope_range},
                                   {"accelerometer_range", sc.accelerometer_range},
                                   {"saturation_fraction", sc.saturation_fraction},
                                   {"saturation_margin_s", sc.saturation_margin_s}})
    out << YAML::Key << key << YAML::Value << value;
  out << YAML::EndMap;
  const DirectErrorOptions& dr = p.estimation.camera.direct;
  out << YAML::Key << "direct" << YAML::Value << YAML::BeginMap;
  for (const auto& [key, value] : {std::pair<const char*, int>{"psf_size", dr.psf_size}, {"blur_poses", dr.blur_poses},
                                   {"max_static_frames", dr.max_static_frames}, {"margin_px", dr.capture.margin_px},
                                   {"max_pixels", dr.capture.max_pixels}})
    out << YAML::Key << key << YAML::Value << value;
  for (const auto& [key, value] :
       {std::pair<const char*, double>{"psf_step_px", dr.psf_step_px}, {"sigma_levels", dr.sigma_levels},
        {"huber_sigmas", dr.huber_sigmas}, {"exposure_time_s", dr.exposure_time_s},
        {"exposure_max_s", dr.exposure_max_s}, {"psf_sigma_px", dr.psf_sigma_px}, {"response_gamma", dr.response_gamma},
        {"static_max_speed_px_s", dr.static_max_speed_px_s}, {"max_view_angle_deg", dr.max_view_angle_deg},
        {"clustered_sigma_window_s", dr.clustered_sigma_window_s}, {"gradient_threshold", dr.capture.gradient_threshold},
        {"saturation", dr.capture.saturation}, {"hull_growth", dr.capture.hull_growth}})
    out << YAML::Key << key << YAML::Value << value;
  out << YAML::Key << "psf_signed" << YAML::Value << dr.psf_signed;
  out << YAML::Key << "psf" << YAML::Value << YAML::Flow << dr.psf << YAML::EndMap;
  const IngestSection& g = p.ingest;
  out << YAML::Key << "ingest" << YAML::Value << YAML::BeginMap << YAML::Key << "url" << YAML::Value << g.url;
  for (const auto& [key, value] : {std::pair<const char*, double>{"max_message_mib", g.max_message_mib},
                                   {"duration_s", g.duration_s}, {"estimate_every_s", g.estimate_every_s},
                                   {"min_data_s", g.min_data_s}, {"sync_every_s", g.sync_every_s},
                                   {"target_sigma_translation_mm", g.target_sigma_translation_mm},
                                   {"target_sigma_rotation_deg", g.target_sigma_rotation_deg},
                                   {"target_sigma_timeshift_ms", g.target_sigma_timeshift_ms}})
    out << YAML::Key << key << YAML::Value << value;
  out << YAML::EndMap;
  const DiscoveryOptions& o = p.discovery;
  out << YAML::Key << "discovery" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "alpha" << YAML::Value << o.alpha;
  out << YAML::Key << "min_relative_gain" << YAML::Value << o.min_relative_gain;
  out << YAML::Key << "max_steps" << YAML::Value << o.max_steps;
  out << YAML::Key << "refit_function_tolerance" << YAML::Value << o.refit_function_tolerance;
  out << YAML::Key << "max_relative_inconsistency" << YAML::Value << o.max_relative_inconsistency;
  out << YAML::Key << "max_tries_per_step" << YAML::Value << o.max_tries_per_step;
  out << YAML::Key << "ambiguous_overlap" << YAML::Value << o.ambiguous_overlap;
  out << YAML::Key << "candidates" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& c : o.candidates) out << c;
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::Key << "plugins" << YAML::Value << YAML::BeginMap << YAML::Key << "path" << YAML::Value
      << YAML::Flow << YAML::BeginSeq;
  for (const auto& d : p.plugin_path) out << d;
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace vical

namespace vical {

Profile WithAbsolutePaths(const Profile& profile) {
  Profile p = profile;
  auto absolute = [](std::string* path) {
    if (!path->empty()) *path = std::filesystem::absolute(*path).lexically_normal().string();
  };
  for (std::string* s : {&p.data.path, &p.data.camchain, &p.data.imu, &p.data.target, &p.data.detection_cache}) absolute(s);
  for (std::string& s : p.plugin_path) absolute(&s);
  return p;
}

}  // namespace vical

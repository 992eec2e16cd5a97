#include "core/util/atomic_file.h"
#include "core/pipeline/report.h"

#include "core/pipeline/plots_json.h"
#include "core/pipeline/report_html.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "core/geometry/so3.h"
#include "core/io/image_codec.h"
#include "core/io/json_writer.h"
#include "core/util/error.h"

namespace vical {

namespace {
// T_cam_imu, timeshift_cam_imu and their sigmas (of the report, or of one camera of a rig); `more`
// adds keys to the sigma object.
void WriteCameraExtrinsicsJson(JsonWriter& w, const Pose& T_cam_imu, double timeshift_s, const Eigen::Vector3d& sigma_t,
                               const Eigen::Vector3d& sigma_r, double sigma_d, const std::function<void()>& more = {}) {
  w.Key("T_cam_imu").Value(Eigen::MatrixXd(T_cam_imu.Matrix()));
  w.Key("timeshift_cam_imu").Value(timeshift_s);
  w.Key("sigma").BeginObject();
  w.Key("T_cam_imu_translation_m").Value(Eigen::MatrixXd(sigma_t));
  w.Key("T_cam_imu_rotation_rad").Value(Eigen::MatrixXd(sigma_r));
  w.Key("timeshift_cam_imu_s").Value(sigma_d);
  if (more) more();
  w.EndObject();
}
}  // namespace

void WriteExtrinsicsJson(JsonWriter& w, const CalibrationReport& r) {
  WriteCameraExtrinsicsJson(w, r.T_cam_imu, r.timeshift_cam_imu_s, r.sigma_translation_m, r.sigma_rotation_rad,
                            r.sigma_timeshift_s);
}

void WriteImuIntrinsicsJson(JsonWriter& w, const ImuIntrinsics& x) {
  w.Key("imu").BeginObject();
  w.Key("accelerometers").BeginObject();
  w.Key("M").Value(Eigen::MatrixXd(x.M_a));
  w.Key("rx_i").Value(Eigen::MatrixXd(Eigen::Vector3d::Zero()));  // the IMU frame is the x axis'
  w.Key("ry_i").Value(Eigen::MatrixXd(x.r_y));
  w.Key("rz_i").Value(Eigen::MatrixXd(x.r_z));
  w.EndObject();
  w.Key("gyroscopes").BeginObject();
  w.Key("M").Value(Eigen::MatrixXd(x.M_g));
  w.Key("A").Value(Eigen::MatrixXd(x.A));
  w.Key("C_gyro_i").Value(Eigen::MatrixXd(x.C_gyro_i));
  w.EndObject();
  w.EndObject();
}

void WriteParametersJson(JsonWriter& w, const std::vector<ParameterEstimate>& parameters) {
  w.Key("parameters").BeginArray();
  for (const auto& p : parameters) {
    w.BeginObject();
    w.Key("name").Value(p.name);
    w.Key("value").Value(Eigen::MatrixXd(p.value));
    w.Key("sigma").Value(Eigen::MatrixXd(p.sigma));
    if (p.sigma_clustered.size() > 0) w.Key("sigma_clustered").Value(Eigen::MatrixXd(p.sigma_clustered));
    w.Key("unit").Value(p.unit);
    w.EndObject();
  }
  w.EndArray();
}

void WriteResidualsJson(JsonWriter& w, const std::map<std::string, ResidualStats>& residuals) {
  auto get = [&](const char* kind) {
    const auto it = residuals.find(kind);
    return it == residuals.end() ? ResidualStats{} : it->second;
  };
  const ResidualStats rp = get("reprojection"), g = get("gyroscope"), a = get("accelerometer");
  w.BeginObject();
  w.Key("reprojection_px_rms").Value(rp.rms);
  w.Key("gyro_rad_s_rms").Value(g.rms);
  w.Key("accel_m_s2_rms").Value(a.rms);
  w.Key("reprojection_px_mean").Value(rp.mean_norm);
  w.Key("gyro_rad_s_mean").Value(g.mean_norm);
  w.Key("accel_m_s2_mean").Value(a.mean_norm);
  w.Key("reprojection_normalized_rms").Value(rp.normalized_rms);
  w.Key("gyro_normalized_rms").Value(g.normalized_rms);
  w.Key("accel_normalized_rms").Value(a.normalized_rms);
  w.Key("corners").Value(rp.count);
  w.Key("imu_samples").Value(g.count);
  // The direct camera error's grey-level residuals, where it was the camera error.
  if (const auto it = residuals.find("direct"); it != residuals.end()) {
    w.Key("direct_levels_rms").Value(it->second.rms);
    w.Key("direct_levels_mean").Value(it->second.mean_norm);
    w.Key("direct_normalized_rms").Value(it->second.normalized_rms);
    w.Key("pixels").Value(it->second.count);
  }
  w.EndObject();
}

namespace {

// The "initialization" object of results.json (of one camera).
void WriteInitializationJson(JsonWriter& w, const InitialEstimate& init) {
  w.BeginObject();
  w.Key("T_cam_imu").Value(Eigen::MatrixXd(init.T_cam_imu.Matrix()));
  w.Key("timeshift_cam_imu").Value(init.timeshift_cam_imu_s);
  w.Key("xcorr_peak").Value(init.xcorr_peak);
  w.Key("gyro_alignment_rms_rad_s").Value(init.gyro_alignment_rms);
  w.Key("pnp_frames").Value(static_cast<int>(init.frame_poses.size()));
  w.Key("pnp_rejected").Value(init.pnp_outliers);
  w.Key("pnp_rms_px").Value(init.pnp_rms_px);
  w.Key("rejected_frames").BeginArray();
  for (const RejectedFrame& f : init.rejected_frames) {
    w.BeginObject();
    w.Key("t_ns").Value(static_cast<long long>(f.t_ns));
    w.Key("frame_index").Value(f.frame_index);
    w.Key("stage").Value(f.stage);
    w.Key("reason").Value(f.reason);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
}

// results.json's "cameras" of a rig (../shared/formats.md): per camera its T_cam_imu, time offset
// and sigmas, T_cn_cnm1 from the previous camera with its sigmas and covariance, residuals, frames
// and initialisation.
void WriteRigCamerasJson(JsonWriter& w, const std::vector<RigCameraResult>& cameras) {
  w.Key("cameras").BeginObject();
  for (const RigCameraResult& c : cameras) {
    w.Key(c.name).BeginObject();
    w.Key("clock").Value(c.clock);
    WriteCameraExtrinsicsJson(w, c.T_cam_imu, c.timeshift_cam_imu_s, c.sigma_translation_m, c.sigma_rotation_rad,
                              c.sigma_timeshift_s, [&] {
                                if (!c.has_T_cn_cnm1) return;
                                w.Key("T_cn_cnm1_translation_m").Value(Eigen::MatrixXd(c.sigma_T_cn_cnm1_translation_m));
                                w.Key("T_cn_cnm1_rotation_rad").Value(Eigen::MatrixXd(c.sigma_T_cn_cnm1_rotation_rad));
                              });
    if (c.has_T_cn_cnm1) {
      w.Key("T_cn_cnm1").Value(Eigen::MatrixXd(c.T_cn_cnm1.Matrix()));
      w.Key("previous").Value(c.previous);
      w.Key("covariance_T_cn_cnm1").Value(Eigen::MatrixXd(c.covariance_T_cn_cnm1));
    }
    w.Key("reprojection_px_rms").Value(c.reprojection.rms);
    w.Key("reprojection_normalized_rms").Value(c.reprojection.normalized_rms);
    w.Key("corners").Value(c.reprojection.count);
    w.Key("frames_total").Value(c.frames_total);
    w.Key("frames_used").Value(c.frames_used);
    w.Key("frames_skipped").Value(c.frames_skipped);
    w.Key("initialization");
    WriteInitializationJson(w, c.init);
    w.EndObject();
  }
  w.EndObject();
}

// results.json's "imus" of a rig (../shared/formats.md): per further IMU its transform from the
// reference IMU (T_i_b), time offset (t_reference = t_i + time_offset), model, sigmas, intrinsics,
// residuals and initial values.
void WriteRigImusJson(JsonWriter& w, const std::vector<RigImuResult>& imus) {
  w.Key("imus").BeginObject();
  for (const RigImuResult& m : imus) {
    w.Key(m.name).BeginObject();
    w.Key("imu_model").Value(m.imu_model);
    w.Key("effects").Value(m.effects);
    w.Key("T_i_b").Value(Eigen::MatrixXd(m.T_i_b.Matrix()));
    w.Key("time_offset").Value(m.time_offset_s);
    w.Key("sigma").BeginObject();
    w.Key("T_i_b_translation_m").Value(Eigen::MatrixXd(m.sigma_translation_m));
    w.Key("T_i_b_rotation_rad").Value(Eigen::MatrixXd(m.sigma_rotation_rad));
    w.Key("time_offset_s").Value(m.sigma_time_offset_s);
    w.EndObject();
    WriteImuIntrinsicsJson(w, m.intrinsics);
    w.Key("gyro_rad_s_rms").Value(m.gyroscope.rms);
    w.Key("accel_m_s2_rms").Value(m.accelerometer.rms);
    w.Key("samples_total").Value(m.samples_total);
    w.Key("samples_used").Value(m.samples_used);
    w.Key("initialization").BeginObject();
    w.Key("T_i_b").Value(Eigen::MatrixXd(m.init_T_i_b.Matrix()));
    w.Key("time_offset").Value(m.init_time_offset_s);
    w.Key("xcorr_peak").Value(m.init_xcorr_peak);
    w.Key("gyro_alignment_rms_rad_s").Value(m.init_alignment_rms);
    w.EndObject();
    w.EndObject();
  }
  w.EndObject();
}

}  // namespace

// Where a camera error's figure is written, relative to the output folder.
static std::string FigureFile(const std::string& camera, const CameraErrorFigure& f) {
  return "figures/" + camera + "-" + f.name + ".png";
}

void WriteResultsJsonObject(JsonWriter& w, const CalibrationReport& r) {
  w.BeginObject();
  w.Key("valid").Value(r.valid);
  w.Key("invalid_reasons").Value(r.invalid_reasons);
  w.Key("imu_model").Value(r.imu_model);
  w.Key("camera_error").Value(r.camera_error);
  w.Key("effects").Value(r.effects);
  w.Key("camera").Value(r.camera);
  WriteExtrinsicsJson(w, r);
  WriteImuIntrinsicsJson(w, r.intrinsics);
  w.Key("gravity_target").Value(Eigen::MatrixXd(r.gravity_target));
  WriteParametersJson(w, r.parameters);
  w.Key("residuals");
  WriteResidualsJson(w, r.residuals);
  w.Key("reprojection_systematic_share").Value(r.reprojection_systematic_share);
  w.Key("noise_levels").BeginObject();
  w.Key("used_for_sigmas").Value(r.noise_levels_used);
  for (const auto& n : r.noise_levels) {
    w.Key(n.kind).BeginObject();
    w.Key("unit").Value(n.unit);
    w.Key("assumed").Value(n.assumed);
    w.Key("estimated").Value(n.estimated);
    w.Key("ratio").Value(n.estimated / n.assumed);
    w.Key("components").Value(n.components);
    w.Key("redundancy").Value(n.redundancy);
    w.EndObject();
  }
  w.EndObject();
  if (r.clustered.window_s > 0) {
    w.Key("clustered_covariance").BeginObject();
    w.Key("window_s").Value(r.clustered.window_s);
    w.Key("clusters").Value(r.clustered.clusters);
    w.EndObject();
  }
  if (r.start_fit) {
    const CalibrationReport::StartFit& s = *r.start_fit;
    w.Key("start_fit").BeginObject();
    w.Key("camera_error").Value(s.camera_error);
    w.Key("T_cam_imu").Value(Eigen::MatrixXd(s.T_cam_imu.Matrix()));
    w.Key("timeshift_cam_imu").Value(s.timeshift_cam_imu_s);
    w.Key("sigma_translation_m").Value(Eigen::MatrixXd(s.sigma_translation_m));
    w.Key("sigma_rotation_rad").Value(Eigen::MatrixXd(s.sigma_rotation_rad));
    w.Key("sigma_timeshift_s").Value(s.sigma_timeshift_s);
    w.Key("wall_s").Value(s.wall_s);
    w.EndObject();
  }
  if (!r.camera_findings.empty()) {
    w.Key("camera_error_findings").BeginObject();
    for (const CalibrationReport::CameraFindings& c : r.camera_findings) {
      w.Key(c.camera).BeginObject();
      w.Key("outlying_rule").Value(c.findings.outlying_rule);
      w.Key("outlying_pixels").BeginArray();
      for (const OutlyingPixel& p : c.findings.outlying_pixels) {
        w.BeginObject();
        w.Key("u").Value(p.u);
        w.Key("v").Value(p.v);
        w.Key("frames_used").Value(p.frames_used);
        w.Key("frames_outlying").Value(p.frames_outlying);
        w.Key("mean_residual").Value(p.mean_residual);
        w.EndObject();
      }
      w.EndArray();
      w.Key("figures").BeginArray();
      for (const CameraErrorFigure& f : c.findings.figures) {
        w.BeginObject();
        w.Key("file").Value(FigureFile(c.camera, f));
        w.Key("caption").Value(f.caption);
        w.EndObject();
      }
      w.EndArray();
      w.EndObject();
    }
    w.EndObject();
  }
  w.Key("solver").BeginObject();
  w.Key("iterations").Value(r.solver.iterations);
  w.Key("wall_s").Value(r.solver.wall_s);
  w.Key("initial_cost").Value(r.solver.initial_cost);
  w.Key("final_cost").Value(r.solver.final_cost);
  w.Key("converged").Value(r.solver.converged);
  w.Key("termination").Value(r.solver.termination);
  w.Key("linear_solver").Value(r.solver.linear_solver);
  w.Key("num_parameters").Value(r.solver.num_parameters);
  w.Key("num_residuals").Value(r.solver.num_residuals);
  w.EndObject();
  w.Key("initialization");
  WriteInitializationJson(w, r.init);
  if (r.cameras.size() > 1) WriteRigCamerasJson(w, r.cameras);
  if (!r.imus.empty()) WriteRigImusJson(w, r.imus);
  if (!r.sensors.empty()) {
    // Each sensor plugin's stream: what modelled it and how much of it was used; its parameters
    // are in "parameters" as "<name>.<leaf>".
    w.Key("sensors").BeginObject();
    for (const SensorResult& s : r.sensors) {
      w.Key(s.name).BeginObject();
      w.Key("type").Value(s.type);
      w.Key("origin").Value(s.origin);
      w.Key("effects").Value(s.effects);
      w.Key("fields").Value(s.fields);
      w.Key("time_offset").Value(s.time_offset_s);
      w.Key("sigma_time_offset_s").Value(s.sigma_time_offset_s);
      w.Key("samples_total").Value(s.samples_total);
      w.Key("samples_used").Value(s.samples_used);
      // Its factors' residuals by kind ("mag0.magnetometer"), in its unit.
      w.Key("unit").Value(s.unit);
      w.Key("residuals").BeginObject();
      for (const auto& [kind, st] : r.residuals) {
        if (kind.rfind(s.name + ".", 0) != 0) continue;
        w.Key(kind).BeginObject();
        w.Key("rms").Value(st.rms);
        w.Key("mean_norm").Value(st.mean_norm);
        w.Key("normalized_rms").Value(st.normalized_rms);
        w.Key("count").Value(st.count);
        w.EndObject();
      }
      w.EndObject();
      w.EndObject();
    }
    w.EndObject();
  }
  w.Key("data").BeginObject();
  w.Key("dataset").Value(r.dataset);
  w.Key("frames_total").Value(r.frames_total);
  w.Key("frames_used").Value(r.frames_used);
  w.Key("frames_skipped").Value(r.frames_skipped);
  w.Key("imu_samples_used").Value(r.imu_samples_used);
  if (!r.exclusions.empty()) {
    w.Key("pose_knots_held").Value(r.pose_knots_held);
    w.Key("exclusions").BeginArray();
    for (const DataExclusion& x : r.exclusions) {
      w.BeginObject();
      w.Key("kind").Value(x.kind);
      if (!x.camera.empty()) w.Key("camera").Value(x.camera);
      w.Key("begin_ns").Value(static_cast<long long>(x.begin_ns));
      w.Key("end_ns").Value(static_cast<long long>(x.end_ns));
      w.Key("message").Value(x.message);
      w.EndObject();
    }
    w.EndArray();
  }
  if (!r.channels.empty()) {
    w.Key("channels").BeginArray();
    for (const ChannelStats& c : r.channels) {
      w.BeginObject();
      w.Key("channel").Value(c.channel);
      w.Key("received").Value(static_cast<long long>(c.received));
      w.Key("accepted").Value(static_cast<long long>(c.accepted));
      w.Key("oversized").Value(static_cast<long long>(c.oversized));
      w.Key("malformed").Value(static_cast<long long>(c.malformed));
      w.Key("duplicates").Value(static_cast<long long>(c.duplicates));
      w.Key("out_of_order").Value(static_cast<long long>(c.out_of_order));
      w.Key("lost").Value(static_cast<long long>(c.lost));
      w.Key("gaps").Value(static_cast<long long>(c.gaps));
      w.Key("largest_gap_s").Value(c.largest_gap_s);
      w.Key("rate_hz").Value(c.rate_hz());
      w.EndObject();
    }
    w.EndArray();
  }
  if (r.detection) {
    const DetectionStats& d = *r.detection;
    w.Key("detection").BeginObject();
    w.Key("images").Value(d.images);
    w.Key("images_skipped").Value(d.skipped);
    w.Key("frames_with_target").Value(d.with_target);
    w.Key("frames_tracked").Value(d.tracked);
    w.Key("from_cache").Value(d.from_cache);
    w.Key("cache").Value(d.cache_dir);
    w.Key("problems").BeginArray();
    for (const auto& p : d.problems) w.Value(p);
    w.EndArray();
    w.EndObject();
  }
  w.EndObject();
  w.Key("timing_s").BeginObject();
  for (const auto& [stage, s] : r.stage_wall_s) w.Key(stage).Value(s);
  w.Key("total").Value(r.total_wall_s);
  w.EndObject();
  w.Key("peak_rss_mib").BeginObject();
  for (const auto& [stage, m] : r.stage_peak_rss_mib) w.Key(stage).Value(m);
  w.EndObject();
  w.Key("warnings").Value(r.warnings);
  w.EndObject();
}

void WriteResultsJson(const CalibrationReport& r, const std::string& path) {
  JsonWriter w;
  WriteResultsJsonObject(w, r);
  w.WriteFile(path);
}

namespace {
std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
}  // namespace

namespace {
// The rig's further cameras in summary.txt.
std::string FormatRigCameras(const std::vector<RigCameraResult>& cameras) {
  std::ostringstream os;
  char buf[256];
  for (size_t k = 1; k < cameras.size(); ++k) {
    const RigCameraResult& c = cameras[k];
    os << "camera " << c.name << ": T_cam_imu (maps IMU to camera):\n";
    const Eigen::Matrix4d T = c.T_cam_imu.Matrix();
    for (int i = 0; i < 4; ++i) {
      std::snprintf(buf, sizeof buf, "  [%12.8f %12.8f %12.8f %12.8f]\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
      os << buf;
    }
    std::snprintf(buf, sizeof buf, "  translation sigma [mm]: %.3f %.3f %.3f; rotation sigma [deg]: %.4f %.4f %.4f\n",
                  c.sigma_translation_m.x() * 1e3, c.sigma_translation_m.y() * 1e3, c.sigma_translation_m.z() * 1e3,
                  c.sigma_rotation_rad.x() * 180 / M_PI, c.sigma_rotation_rad.y() * 180 / M_PI,
                  c.sigma_rotation_rad.z() * 180 / M_PI);
    os << buf;
    std::snprintf(buf, sizeof buf, "  timeshift_cam_imu: %.6f s (sigma %.6f s)%s\n", c.timeshift_cam_imu_s,
                  c.sigma_timeshift_s, c.clock == c.name ? "" : (" [tied to " + c.clock + "]").c_str());
    os << buf;
    if (c.has_T_cn_cnm1) {
      const Eigen::Vector3d t = c.T_cn_cnm1.t;
      std::snprintf(buf, sizeof buf,
                    "  T_%s_%s: translation [%.5f %.5f %.5f] m (sigma %.3f %.3f %.3f mm, baseline %.5f m), rotation "
                    "%.4f deg (sigma %.4f %.4f %.4f deg)\n",
                    c.name.c_str(), c.previous.c_str(), t.x(), t.y(), t.z(), c.sigma_T_cn_cnm1_translation_m.x() * 1e3,
                    c.sigma_T_cn_cnm1_translation_m.y() * 1e3, c.sigma_T_cn_cnm1_translation_m.z() * 1e3, t.norm(),
                    RotationAngle(c.T_cn_cnm1.R) * 180 / M_PI, c.sigma_T_cn_cnm1_rotation_rad.x() * 180 / M_PI,
                    c.sigma_T_cn_cnm1_rotation_rad.y() * 180 / M_PI, c.sigma_T_cn_cnm1_rotation_rad.z() * 180 / M_PI);
      os << buf;
    }
    std::snprintf(buf, sizeof buf, "  %d of %d frames used, corner rms %.4f px\n", c.frames_used, c.frames_total,
                  c.reprojection.rms);
    os << buf;
  }
  return os.str();
}
}  // namespace

std::string FormatSummary(const CalibrationReport& r) {
  std::ostringstream os;
  char buf[256];
  if (!r.valid) {
    os << "CALIBRATION FAILED: the result below is not a usable calibration.\n";
    for (const auto& why : r.invalid_reasons) os << "  - " << why << "\n";
    os << "\n";
  }
  std::string cameras = r.camera;
  for (size_t k = 1; k < r.cameras.size(); ++k) cameras += ", " + r.cameras[k].name;
  std::string imus = "imu0";
  for (const RigImuResult& m : r.imus) imus += ", " + m.name;
  os << "vical calibration of " << cameras << " / " << imus << " from " << r.dataset << "\n";
  os << "models: imu " << r.imu_model << ", camera error " << r.camera_error << ", effects [";
  for (size_t i = 0; i < r.effects.size(); ++i) os << (i ? ", " : "") << r.effects[i];
  os << "]\n\nT_cam_imu (maps IMU to camera):\n";
  const Eigen::Matrix4d T = r.T_cam_imu.Matrix();
  for (int i = 0; i < 4; ++i) {
    std::snprintf(buf, sizeof buf, "  [%12.8f %12.8f %12.8f %12.8f]\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
    os << buf;
  }
  std::snprintf(buf, sizeof buf, "translation sigma [mm]: %.3f %.3f %.3f\n", r.sigma_translation_m.x() * 1e3,
                r.sigma_translation_m.y() * 1e3, r.sigma_translation_m.z() * 1e3);
  os << buf;
  std::snprintf(buf, sizeof buf, "rotation sigma [deg]:   %.4f %.4f %.4f (about camera axes)\n",
                r.sigma_rotation_rad.x() * 180 / M_PI, r.sigma_rotation_rad.y() * 180 / M_PI,
                r.sigma_rotation_rad.z() * 180 / M_PI);
  os << buf;
  std::snprintf(buf, sizeof buf, "timeshift_cam_imu: %.6f s (sigma %.6f s)  [t_imu = t_cam + shift]\n",
                r.timeshift_cam_imu_s, r.sigma_timeshift_s);
  os << buf;
  std::snprintf(buf, sizeof buf, "gravity_target: [%.4f %.4f %.4f] m/s^2\n\n", r.gravity_target.x(),
                r.gravity_target.y(), r.gravity_target.z());
  os << buf;
  if (r.cameras.size() > 1) os << FormatRigCameras(r.cameras) << "\n";
  for (const RigImuResult& m : r.imus) {
    os << "imu " << m.name << " (" << m.imu_model << "): T_i_b (maps " << "the reference IMU to " << m.name << "):\n";
    const Eigen::Matrix4d T = m.T_i_b.Matrix();
    for (int i = 0; i < 4; ++i) {
      std::snprintf(buf, sizeof buf, "  [%12.8f %12.8f %12.8f %12.8f]\n", T(i, 0), T(i, 1), T(i, 2), T(i, 3));
      os << buf;
    }
    std::snprintf(buf, sizeof buf,
                  "  translation sigma [mm]: %.3f %.3f %.3f; rotation sigma [deg]: %.4f %.4f %.4f\n"
                  "  time_offset: %.6f s (sigma %.6f s)  [t_reference = t_imu + offset]; %d of %d samples used\n\n",
                  m.sigma_translation_m.x() * 1e3, m.sigma_translation_m.y() * 1e3, m.sigma_translation_m.z() * 1e3,
                  m.sigma_rotation_rad.x() * 180 / M_PI, m.sigma_rotation_rad.y() * 180 / M_PI,
                  m.sigma_rotation_rad.z() * 180 / M_PI, m.time_offset_s, m.sigma_time_offset_s, m.samples_used,
                  m.samples_total);
    os << buf;
  }
  os << "residuals (rms / mean norm / normalised rms):\n";
  for (const auto& [kind, st] : r.residuals) {
    const auto [sensor, leaf] = SplitEffectName(kind);  // "cam1.reprojection", "imu1.gyroscope", "mag0.magnetometer"
    const char* unit = leaf == "reprojection" ? "px" : leaf == "direct" ? "levels" : leaf == "gyroscope" ? "rad/s" : "m/s^2";
    for (const SensorResult& x : r.sensors)
      if (x.name == sensor) unit = x.unit.c_str();
    std::snprintf(buf, sizeof buf, "  %-14s %10.5g / %10.5g %-6s  %.3f  (%d measurements)\n", kind.c_str(), st.rms,
                  st.mean_norm, unit, st.normalized_rms, st.count);
    os << buf;
  }
  for (const SensorResult& x : r.sensors) {
    std::snprintf(buf, sizeof buf, "sensor %s (%s, %s): %d of %d samples used, time offset %.6f s (sigma %.6f s)  [t_imu = t_%s + offset]\n",
                  x.name.c_str(), x.type.c_str(), x.origin.c_str(), x.samples_used, x.samples_total, x.time_offset_s,
                  x.sigma_time_offset_s, x.name.c_str());
    os << buf;
    for (const ParameterEstimate& p : r.parameters) {
      if (p.name.rfind(x.name + ".", 0) != 0 || p.name == x.name + ".time_offset") continue;
      os << "  " << p.name << " [" << p.unit << "]:";
      for (int i = 0; i < p.value.size(); ++i) {
        std::snprintf(buf, sizeof buf, " %.6g", p.value[i]);
        os << buf;
      }
      os << "  sigma";
      for (int i = 0; i < p.sigma.size(); ++i) {
        std::snprintf(buf, sizeof buf, " %.2g", p.sigma[i]);
        os << buf;
      }
      os << "\n";
    }
  }
  if (!r.noise_levels.empty()) {
    os << "noise levels from the data (variance components)" << (r.noise_levels_used ? ", used for the sigmas" : "")
       << ":\n";
    for (const auto& n : r.noise_levels) {
      std::snprintf(buf, sizeof buf, "  %-14s %10.4g %-6s  (assumed %.4g, ratio %.3f)\n", n.kind.c_str(), n.estimated,
                    n.unit.c_str(), n.assumed, n.estimated / n.assumed);
      os << buf;
    }
  }
  if (r.clustered.window_s > 0) {
    std::snprintf(buf, sizeof buf,
                  "clustered sigmas (a misfit alike within %.3g s, %d clusters), each with its ratio to the model's:\n",
                  r.clustered.window_s, r.clustered.clusters);
    os << buf;
    for (const ParameterEstimate& p : r.parameters) {
      if (p.sigma_clustered.size() != p.sigma.size()) continue;
      os << "  " << p.name << " [" << p.unit << "]:";
      for (int i = 0; i < p.sigma.size(); ++i) {
        std::snprintf(buf, sizeof buf, " %.2g (%.2f)", p.sigma_clustered[i], p.sigma_clustered[i] / p.sigma[i]);
        os << buf;
      }
      os << "\n";
    }
  }
  std::snprintf(buf, sizeof buf,
                "\nsolver: %d iterations, cost %.6g -> %.6g, %s, %.2f s (%s)\n", r.solver.iterations,
                r.solver.initial_cost, r.solver.final_cost, r.solver.termination.c_str(), r.solver.wall_s,
                r.solver.linear_solver.c_str());
  os << buf;
  std::snprintf(buf, sizeof buf, "data: %d of %d frames used, %d IMU samples\n", r.frames_used, r.frames_total,
                r.imu_samples_used);
  os << buf;
  // Every stage, loading and detection included, in the order they ran.
  os << "time: total " << Fixed(r.total_wall_s, 2) << " s (";
  bool first = true;
  for (const char* stage : {"load", "detect", "check", "initialise", "build", "optimise", "refit", "covariance", "report", "noise levels"}) {
    const auto it = r.stage_wall_s.find(stage);
    if (it == r.stage_wall_s.end()) continue;
    os << (first ? "" : ", ") << stage << (std::string(stage) == "detect" ? " (in load) " : " ") << Fixed(it->second, 2);
    first = false;
  }
  os << ")\n";
  if (r.detection) {
    std::snprintf(buf, sizeof buf, "detection: target in %d of %d images (%d tracked), %d images unusable%s%s\n",
                  r.detection->with_target, r.detection->images, r.detection->tracked, r.detection->skipped,
                  r.detection->from_cache ? "; read from the cache " : "",
                  r.detection->from_cache ? r.detection->cache_dir.c_str() : "");
    os << buf;
  }
  if (!r.init.rejected_frames.empty()) {
    int at_init = 0;
    for (const auto& f : r.init.rejected_frames) at_init += f.stage == "initialisation" ? 1 : 0;
    std::snprintf(buf, sizeof buf, "frames rejected: %zu (%d at initialisation, %zu after the fit; see results.json)\n",
                  r.init.rejected_frames.size(), at_init, r.init.rejected_frames.size() - at_init);
    os << buf;
  }
  std::snprintf(buf, sizeof buf, "initialisation: time offset %.4f s (xcorr peak %.3f), rotation %.3f deg from the result\n",
                r.init.timeshift_cam_imu_s, r.init.xcorr_peak,
                RotationAngle(r.init.T_cam_imu.R.transpose() * r.T_cam_imu.R) * 180 / M_PI);
  os << buf;
  if (!r.warnings.empty()) {
    os << "\nwarnings:\n";
    for (const auto& w : r.warnings) os << "  - " << w << "\n";
  }
  return os.str();
}

void WriteFailedResultsJson(const std::string& dataset, const std::string& reason, const std::string& out_dir) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) VICAL_THROW(out_dir << ": cannot create output folder: " << ec.message());
  const std::filesystem::path dir(out_dir);
  JsonWriter w;
  w.BeginObject();
  w.Key("valid").Value(false);
  w.Key("invalid_reasons").Value(std::vector<std::string>{reason});
  w.Key("data").BeginObject();
  w.Key("dataset").Value(dataset);
  w.EndObject();
  w.EndObject();
  w.WriteFile((dir / "results.json").string());
  for (const char* stale : {"camchain-imucam.yaml", "imu.yaml"}) std::filesystem::remove(dir / stale, ec);
}

namespace {
// A further IMU's <name>.yaml.
KalibrImuResult FurtherImuYaml(const RigImuResult& m) {
  KalibrImuResult y;
  y.name = m.name;
  y.model = m.kalibr_model;
  y.imu.noise = m.noise;
  y.imu.rostopic = "/" + m.name;
  y.accel_M = m.intrinsics.M_a;
  y.gyro_M = m.intrinsics.M_g;
  y.C_gyro_i = m.intrinsics.C_gyro_i;
  y.gyro_A = m.intrinsics.A;
  y.ry_i = m.intrinsics.r_y;
  y.rz_i = m.intrinsics.r_z;
  y.T_i_b = m.T_i_b.Matrix();
  y.time_offset = m.time_offset_s;
  return y;
}
}  // namespace

void WriteCalibrationOutputs(const CalibrationReport& r, const std::string& out_dir) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) VICAL_THROW(out_dir << ": cannot create output folder: " << ec.message());
  const std::filesystem::path dir(out_dir);
  // Each file is written atomically, and results.json last, an older one removed first: where a
  // results.json is, the files beside it are from its run (a run killed on the way leaves none).
  std::filesystem::remove(dir / "results.json", ec);
  for (const char* stale : {"report.html", "plots.json", "frames.json", "corner-residuals.csv", "profile.yaml",
                            "imu-residuals.csv"})
    std::filesystem::remove(dir / stale, ec);
  // Temporaries of an earlier run killed while writing these files ("results.json.tmp.<pid>.<n>").
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    for (const char* ours : {"results.json", "camchain-imucam.yaml", "imu.yaml", "summary.txt",
                             "failed-camchain-imucam.yaml", "failed-imu.yaml", "plots.json", "report.html",
                             "frames.json", "corner-residuals.csv", "profile.yaml", "imu-residuals.csv"})
      if (name.rfind(std::string(ours) + ".tmp.", 0) == 0) std::filesystem::remove(e.path(), ec);
  }
  // A failed calibration keeps its numbers for inspection, under names no tool takes for a result.
  const std::string prefix = r.valid ? "" : "failed-";
  WriteKalibrCamchain((dir / (prefix + "camchain-imucam.yaml")).string(), r.camchain);
  WriteKalibrImu((dir / (prefix + "imu.yaml")).string(), r.imu);
  // A rig's further IMUs: <name>.yaml each, Kalibr's keys with T_i_b and time_offset.
  for (const RigImuResult& m : r.imus) WriteKalibrImu((dir / (prefix + m.name + ".yaml")).string(), FurtherImuYaml(m));
  if (!r.valid) {
    for (const char* stale : {"camchain-imucam.yaml", "imu.yaml"}) std::filesystem::remove(dir / stale, ec);
    for (const RigImuResult& m : r.imus) std::filesystem::remove(dir / (m.name + ".yaml"), ec);
  }
  WriteFileAtomically((dir / "summary.txt").string(), FormatSummary(r));
  if (!r.plots.empty()) WritePlotsJson(r.plots, (dir / "plots.json").string());
  if (r.frames) WriteFrameLedger(*r.frames, out_dir);
  if (!r.imu_residuals.empty()) WriteImuResiduals(r.imu_residuals, (dir / "imu-residuals.csv").string());
  if (!r.profile_yaml.empty()) WriteFileAtomically((dir / "profile.yaml").string(), r.profile_yaml);
  std::filesystem::remove_all(dir / "figures", ec);
  for (const CalibrationReport::CameraFindings& c : r.camera_findings)
    for (const CameraErrorFigure& f : c.findings.figures) {
      std::filesystem::create_directories(dir / "figures", ec);
      if (ec) VICAL_THROW((dir / "figures").string() << ": cannot create the figures folder: " << ec.message());
      const cv::Mat image(f.height, f.width, CV_8UC1, const_cast<uint8_t*>(f.grey.data()));
      const std::vector<uint8_t> png = EncodePng(image);
      WriteFileAtomically((dir / FigureFile(c.camera, f)).string(), std::string(png.begin(), png.end()));
    }
  WriteResultsJson(r, (dir / "results.json").string());
  // The report is drawn from the files just written, as `vical report` draws it.
  WriteHtmlReport(out_dir);
}

}  // namespace vical

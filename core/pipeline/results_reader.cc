#include "core/pipeline/results_reader.h"

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/pipeline/json_reader.h"
#include "core/util/error.h"

namespace vical {
using nlohmann::json;

ResultsFile ReadResultsJson(const std::string& path) {
  // The format's deepest value is four levels down.
  const json doc = ParseJsonFile(path, "results.json");
  const JsonReader r{path};
  ResultsFile f;
  f.valid = r.Bool(r.Key(doc, "", "valid"), "/valid");
  f.invalid_reasons = r.Strings(r.Key(doc, "", "invalid_reasons"), "/invalid_reasons");
  const json& data = r.Key(doc, "", "data");
  f.dataset = r.String(r.Key(data, "/data", "dataset"), "/data/dataset");
  f.has_calibration = doc.contains("T_cam_imu");
  if (!f.has_calibration) {
    if (f.valid) r.Fail("/T_cam_imu", "missing (a valid result has a calibration)");
    return f;
  }
  f.imu_model = r.String(r.Key(doc, "", "imu_model"), "/imu_model");
  f.camera_error = r.String(r.Key(doc, "", "camera_error"), "/camera_error");
  f.camera = r.String(r.Key(doc, "", "camera"), "/camera");
  f.effects = r.Strings(r.Key(doc, "", "effects"), "/effects");

  f.T_cam_imu = ReadRigidTransform(r, doc, "", "T_cam_imu");
  ReadExtrinsicsSigmas(r, doc, "", &f.timeshift_cam_imu_s, &f.sigma_translation_m, &f.sigma_rotation_rad,
                       &f.sigma_timeshift_s);
  f.gravity_target = r.Vector(r.Key(doc, "", "gravity_target"), "/gravity_target", 3);
  f.intrinsics = ReadImuIntrinsics(r, doc, "");

  f.parameters = ReadParameters(r, doc, "");
  f.residuals = ReadNumbers(r, r.Key(doc, "", "residuals"), "/residuals");

  if (doc.contains("noise_levels")) {
    const json& nl = doc["noise_levels"];
    if (!nl.is_object()) r.Fail("/noise_levels", "expected an object");
    for (const auto& [kind, v] : nl.items()) {
      const std::string at = "/noise_levels/" + kind;
      if (kind == "used_for_sigmas") {
        f.noise_levels_used = r.Bool(v, at);
        continue;
      }
      CalibrationReport::NoiseLevel n;
      n.kind = kind;
      n.unit = r.String(r.Key(v, at, "unit"), at + "/unit");
      n.assumed = r.Number(r.Key(v, at, "assumed"), at + "/assumed");
      n.estimated = r.Number(r.Key(v, at, "estimated"), at + "/estimated");
      n.components = r.Number(r.Key(v, at, "components"), at + "/components");
      n.redundancy = r.Number(r.Key(v, at, "redundancy"), at + "/redundancy");
      f.noise_levels.push_back(std::move(n));
    }
  }
  const json& solver = r.Key(doc, "", "solver");
  if (solver.is_object() && solver.contains("num_parameters"))
    f.num_parameters = r.Int(solver["num_parameters"], "/solver/num_parameters");
  f.solver_iterations = r.Int(r.Key(solver, "/solver", "iterations"), "/solver/iterations");
  f.solver_initial_cost = r.Number(r.Key(solver, "/solver", "initial_cost"), "/solver/initial_cost");
  f.solver_final_cost = r.Number(r.Key(solver, "/solver", "final_cost"), "/solver/final_cost");
  f.solver_wall_s = r.Number(r.Key(solver, "/solver", "wall_s"), "/solver/wall_s");
  f.solver_converged = r.Bool(r.Key(solver, "/solver", "converged"), "/solver/converged");
  f.frames_total = r.Int(r.Key(data, "/data", "frames_total"), "/data/frames_total");
  f.frames_used = r.Int(r.Key(data, "/data", "frames_used"), "/data/frames_used");
  f.imu_samples_used = r.Int(r.Key(data, "/data", "imu_samples_used"), "/data/imu_samples_used");
  f.warnings = r.Strings(r.Key(doc, "", "warnings"), "/warnings");
  if (doc.contains("cameras")) {
    const json& cameras = doc["cameras"];
    if (!cameras.is_object()) r.Fail("/cameras", "expected an object of cameras");
    for (const auto& [name, c] : cameras.items()) {
      const std::string at = "/cameras/" + name;
      RigCameraResult cam;
      cam.name = name;
      cam.clock = r.String(r.Key(c, at, "clock"), at + "/clock");
      cam.T_cam_imu = Pose::FromMatrix(ReadRigidTransform(r, c, at, "T_cam_imu"));
      ReadExtrinsicsSigmas(r, c, at, &cam.timeshift_cam_imu_s, &cam.sigma_translation_m, &cam.sigma_rotation_rad,
                           &cam.sigma_timeshift_s);
      const json& s = r.Key(c, at, "sigma");
      cam.has_T_cn_cnm1 = c.contains("T_cn_cnm1");
      if (cam.has_T_cn_cnm1) {
        cam.T_cn_cnm1 = Pose::FromMatrix(ReadRigidTransform(r, c, at, "T_cn_cnm1"));
        cam.previous = r.String(r.Key(c, at, "previous"), at + "/previous");
        cam.covariance_T_cn_cnm1 = r.Matrix(r.Key(c, at, "covariance_T_cn_cnm1"), at + "/covariance_T_cn_cnm1", 6, 6);
        cam.sigma_T_cn_cnm1_translation_m =
            r.Vector(r.Key(s, at + "/sigma", "T_cn_cnm1_translation_m"), at + "/sigma/T_cn_cnm1_translation_m", 3);
        cam.sigma_T_cn_cnm1_rotation_rad =
            r.Vector(r.Key(s, at + "/sigma", "T_cn_cnm1_rotation_rad"), at + "/sigma/T_cn_cnm1_rotation_rad", 3);
      }
      cam.frames_total = r.Int(r.Key(c, at, "frames_total"), at + "/frames_total");
      cam.frames_used = r.Int(r.Key(c, at, "frames_used"), at + "/frames_used");
      cam.reprojection.rms = r.Number(r.Key(c, at, "reprojection_px_rms"), at + "/reprojection_px_rms");
      cam.reprojection.count = r.Int(r.Key(c, at, "corners"), at + "/corners");
      f.cameras.push_back(std::move(cam));
    }
  }
  if (doc.contains("imus")) {
    const json& imus = doc["imus"];
    if (!imus.is_object()) r.Fail("/imus", "expected an object of IMUs");
    for (const auto& [name, m] : imus.items()) {
      const std::string at = "/imus/" + name;
      RigImuResult imu;
      imu.name = name;
      imu.imu_model = r.String(r.Key(m, at, "imu_model"), at + "/imu_model");
      imu.effects = r.Strings(r.Key(m, at, "effects"), at + "/effects");
      imu.T_i_b = Pose::FromMatrix(ReadRigidTransform(r, m, at, "T_i_b"));
      imu.time_offset_s = r.FiniteNumber(r.Key(m, at, "time_offset"), at + "/time_offset");
      const json& s = r.Key(m, at, "sigma");
      imu.sigma_translation_m = r.Vector(r.Key(s, at + "/sigma", "T_i_b_translation_m"), at + "/sigma/T_i_b_translation_m", 3);
      imu.sigma_rotation_rad = r.Vector(r.Key(s, at + "/sigma", "T_i_b_rotation_rad"), at + "/sigma/T_i_b_rotation_rad", 3);
      imu.sigma_time_offset_s = r.Number(r.Key(s, at + "/sigma", "time_offset_s"), at + "/sigma/time_offset_s");
      imu.intrinsics = ReadImuIntrinsics(r, m, at);
      imu.gyroscope.rms = r.Number(r.Key(m, at, "gyro_rad_s_rms"), at + "/gyro_rad_s_rms");
      imu.accelerometer.rms = r.Number(r.Key(m, at, "accel_m_s2_rms"), at + "/accel_m_s2_rms");
      imu.samples_total = r.Int(r.Key(m, at, "samples_total"), at + "/samples_total");
      imu.samples_used = r.Int(r.Key(m, at, "samples_used"), at + "/samples_used");
      f.imus.push_back(std::move(imu));
    }
  }
  return f;
}

}  // namespace vical

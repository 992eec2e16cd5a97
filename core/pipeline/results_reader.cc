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

  f.T_cam_imu = r.Matrix(doc["T_cam_imu"], "/T_cam_imu", 4, 4);
  const Eigen::Matrix3d R = f.T_cam_imu.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 || R.determinant() < 0 ||
      (f.T_cam_imu.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() != 0)
    r.Fail("/T_cam_imu", "not a rigid transform (rotation part not orthonormal, or last row not 0 0 0 1)");
  f.timeshift_cam_imu_s = r.FiniteNumber(r.Key(doc, "", "timeshift_cam_imu"), "/timeshift_cam_imu");
  const json& sigma = r.Key(doc, "", "sigma");
  f.sigma_translation_m = r.Vector(r.Key(sigma, "/sigma", "T_cam_imu_translation_m"), "/sigma/T_cam_imu_translation_m", 3);
  f.sigma_rotation_rad = r.Vector(r.Key(sigma, "/sigma", "T_cam_imu_rotation_rad"), "/sigma/T_cam_imu_rotation_rad", 3);
  f.sigma_timeshift_s = r.Number(r.Key(sigma, "/sigma", "timeshift_cam_imu_s"), "/sigma/timeshift_cam_imu_s");
  f.gravity_target = r.Vector(r.Key(doc, "", "gravity_target"), "/gravity_target", 3);

  const json& imu = r.Key(doc, "", "imu");
  const json& acc = r.Key(imu, "/imu", "accelerometers");
  const json& gyr = r.Key(imu, "/imu", "gyroscopes");
  f.intrinsics.M_a = r.Matrix(r.Key(acc, "/imu/accelerometers", "M"), "/imu/accelerometers/M", 3, 3);
  f.intrinsics.r_y = r.Vector(r.Key(acc, "/imu/accelerometers", "ry_i"), "/imu/accelerometers/ry_i", 3);
  f.intrinsics.r_z = r.Vector(r.Key(acc, "/imu/accelerometers", "rz_i"), "/imu/accelerometers/rz_i", 3);
  f.intrinsics.M_g = r.Matrix(r.Key(gyr, "/imu/gyroscopes", "M"), "/imu/gyroscopes/M", 3, 3);
  f.intrinsics.A = r.Matrix(r.Key(gyr, "/imu/gyroscopes", "A"), "/imu/gyroscopes/A", 3, 3);
  f.intrinsics.C_gyro_i = r.Matrix(r.Key(gyr, "/imu/gyroscopes", "C_gyro_i"), "/imu/gyroscopes/C_gyro_i", 3, 3);

  const json& parameters = r.Array(doc, "", "parameters");
  for (size_t i = 0; i < parameters.size(); ++i) {
    const std::string at = "/parameters/" + std::to_string(i);
    const json& p = parameters[i];
    ParameterEstimate e;
    e.name = r.String(r.Key(p, at, "name"), at + "/name");
    e.value = r.Vector(r.Key(p, at, "value"), at + "/value");
    e.sigma = r.Vector(r.Key(p, at, "sigma"), at + "/sigma");
    e.unit = r.String(r.Key(p, at, "unit"), at + "/unit");
    f.parameters.push_back(std::move(e));
  }
  const json& residuals = r.Key(doc, "", "residuals");
  if (!residuals.is_object()) r.Fail("/residuals", "expected an object");
  for (const auto& [key, value] : residuals.items()) f.residuals[key] = r.Number(value, "/residuals/" + key);

  const json& solver = r.Key(doc, "", "solver");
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
      cam.T_cam_imu = Pose::FromMatrix(r.Matrix(r.Key(c, at, "T_cam_imu"), at + "/T_cam_imu", 4, 4));
      cam.timeshift_cam_imu_s = r.FiniteNumber(r.Key(c, at, "timeshift_cam_imu"), at + "/timeshift_cam_imu");
      const json& s = r.Key(c, at, "sigma");
      cam.sigma_translation_m = r.Vector(r.Key(s, at + "/sigma", "T_cam_imu_translation_m"), at + "/sigma/T_cam_imu_translation_m", 3);
      cam.sigma_rotation_rad = r.Vector(r.Key(s, at + "/sigma", "T_cam_imu_rotation_rad"), at + "/sigma/T_cam_imu_rotation_rad", 3);
      cam.sigma_timeshift_s = r.Number(r.Key(s, at + "/sigma", "timeshift_cam_imu_s"), at + "/sigma/timeshift_cam_imu_s");
      cam.has_T_cn_cnm1 = c.contains("T_cn_cnm1");
      if (cam.has_T_cn_cnm1) {
        cam.T_cn_cnm1 = Pose::FromMatrix(r.Matrix(c["T_cn_cnm1"], at + "/T_cn_cnm1", 4, 4));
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
      imu.T_i_b = Pose::FromMatrix(r.Matrix(r.Key(m, at, "T_i_b"), at + "/T_i_b", 4, 4));
      imu.time_offset_s = r.FiniteNumber(r.Key(m, at, "time_offset"), at + "/time_offset");
      const json& s = r.Key(m, at, "sigma");
      imu.sigma_translation_m = r.Vector(r.Key(s, at + "/sigma", "T_i_b_translation_m"), at + "/sigma/T_i_b_translation_m", 3);
      imu.sigma_rotation_rad = r.Vector(r.Key(s, at + "/sigma", "T_i_b_rotation_rad"), at + "/sigma/T_i_b_rotation_rad", 3);
      imu.sigma_time_offset_s = r.Number(r.Key(s, at + "/sigma", "time_offset_s"), at + "/sigma/time_offset_s");
      const json& in = r.Key(m, at, "imu");
      const json& acc = r.Key(in, at + "/imu", "accelerometers");
      const json& gyr = r.Key(in, at + "/imu", "gyroscopes");
      imu.intrinsics.M_a = r.Matrix(r.Key(acc, at + "/imu/accelerometers", "M"), at + "/imu/accelerometers/M", 3, 3);
      imu.intrinsics.r_y = r.Vector(r.Key(acc, at + "/imu/accelerometers", "ry_i"), at + "/imu/accelerometers/ry_i", 3);
      imu.intrinsics.r_z = r.Vector(r.Key(acc, at + "/imu/accelerometers", "rz_i"), at + "/imu/accelerometers/rz_i", 3);
      imu.intrinsics.M_g = r.Matrix(r.Key(gyr, at + "/imu/gyroscopes", "M"), at + "/imu/gyroscopes/M", 3, 3);
      imu.intrinsics.A = r.Matrix(r.Key(gyr, at + "/imu/gyroscopes", "A"), at + "/imu/gyroscopes/A", 3, 3);
      imu.intrinsics.C_gyro_i = r.Matrix(r.Key(gyr, at + "/imu/gyroscopes", "C_gyro_i"), at + "/imu/gyroscopes/C_gyro_i", 3, 3);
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

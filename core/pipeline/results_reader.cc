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
  return f;
}

}  // namespace vical

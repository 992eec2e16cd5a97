#include "core/pipeline/results_reader.h"

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/util/error.h"

namespace vical {
namespace {

using nlohmann::json;

// One key's place in the document, for errors: "/sigma/timeshift_cam_imu_s".
struct Reader {
  const std::string& path;

  [[noreturn]] void Fail(const std::string& where, const std::string& what) const {
    VICAL_THROW(path << ": " << (where.empty() ? "/" : where) << ": " << what);
  }
  const json& Key(const json& object, const std::string& where, const char* key) const {
    if (!object.is_object()) Fail(where, "expected an object");
    const auto it = object.find(key);
    if (it == object.end()) Fail(where + "/" + key, "missing");
    return *it;
  }
  double Number(const json& v, const std::string& where) const {
    if (v.is_null()) return NAN;
    if (!v.is_number()) Fail(where, "expected a number or null");
    return v.get<double>();
  }
  double FiniteNumber(const json& v, const std::string& where) const {
    const double x = Number(v, where);
    if (!std::isfinite(x)) Fail(where, "expected a finite number");
    return x;
  }
  int Int(const json& v, const std::string& where) const {
    if (!v.is_number_integer()) Fail(where, "expected an integer");
    const auto x = v.get<long long>();
    if (x < -(1ll << 31) || x >= (1ll << 31)) Fail(where, "integer out of range");
    return static_cast<int>(x);
  }
  bool Bool(const json& v, const std::string& where) const {
    if (!v.is_boolean()) Fail(where, "expected true or false");
    return v.get<bool>();
  }
  std::string String(const json& v, const std::string& where) const {
    if (!v.is_string()) Fail(where, "expected a string");
    return v.get<std::string>();
  }
  std::vector<std::string> Strings(const json& v, const std::string& where) const {
    if (!v.is_array()) Fail(where, "expected an array of strings");
    std::vector<std::string> out;
    for (size_t i = 0; i < v.size(); ++i) out.push_back(String(v[i], where + "/" + std::to_string(i)));
    return out;
  }
  Eigen::VectorXd Vector(const json& v, const std::string& where, int size = -1) const {
    if (!v.is_array()) Fail(where, "expected an array of numbers");
    if (size >= 0 && static_cast<int>(v.size()) != size) Fail(where, "expected " + std::to_string(size) + " numbers");
    Eigen::VectorXd out(v.size());
    for (size_t i = 0; i < v.size(); ++i) out[i] = Number(v[i], where + "/" + std::to_string(i));
    return out;
  }
  Eigen::MatrixXd Matrix(const json& v, const std::string& where, int rows, int cols) const {
    if (!v.is_array() || static_cast<int>(v.size()) != rows)
      Fail(where, "expected " + std::to_string(rows) + " rows of " + std::to_string(cols) + " numbers");
    Eigen::MatrixXd m(rows, cols);
    for (int r = 0; r < rows; ++r) {
      const std::string row = where + "/" + std::to_string(r);
      m.row(r) = Vector(v[r], row, cols).transpose();
      if (!m.row(r).allFinite()) Fail(row, "expected finite numbers");
    }
    return m;
  }
};

}  // namespace

ResultsFile ReadResultsJson(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) VICAL_THROW(path << ": cannot be opened");
  std::stringstream text;
  text << in.rdbuf();
  // Nesting is limited (the format's deepest value is four levels down): deeper input is refused
  // before it costs memory. The parser reports each value's depth to the callback.
  const auto limit_depth = [&](int depth, json::parse_event_t, json&) {
    if (depth > 64) VICAL_THROW(path << ": nested deeper than 64 levels; not a results.json");
    return true;
  };
  json doc;
  try {
    doc = json::parse(text.str(), limit_depth);
  } catch (const json::parse_error& e) {
    VICAL_THROW(path << ": not valid JSON (byte " << e.byte << "): " << e.what());
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    VICAL_THROW(path << ": not valid JSON: " << e.what());
  }
  const Reader r{path};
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

  const json& parameters = r.Key(doc, "", "parameters");
  if (!parameters.is_array()) r.Fail("/parameters", "expected an array");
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

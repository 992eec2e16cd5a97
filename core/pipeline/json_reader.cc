#include "core/pipeline/json_reader.h"

#include <Eigen/Geometry>
#include <fstream>
#include <sstream>

namespace vical {
using nlohmann::json;

nlohmann::json ParseJsonFile(const std::string& path, const std::string& what) {
  using json = nlohmann::json;
  std::ifstream in(path, std::ios::binary);
  if (!in) VICAL_THROW(path << ": cannot be opened");
  std::stringstream text;
  text << in.rdbuf();
  // The parser reports each value's depth to the callback.
  const auto limit_depth = [&](int depth, json::parse_event_t, json&) {
    if (depth > 64) VICAL_THROW(path << ": nested deeper than 64 levels; not a " << what);
    return true;
  };
  try {
    return json::parse(text.str(), limit_depth);
  } catch (const json::parse_error& e) {
    VICAL_THROW(path << ": not valid JSON (byte " << e.byte << "): " << e.what());
  } catch (const json::exception& e) {  // e.g. a number too large for a double
    VICAL_THROW(path << ": not valid JSON: " << e.what());
  }
}

// The 4x4 rigid transform `key` of `obj` (at JSON pointer `at`).
Eigen::Matrix4d ReadRigidTransform(const JsonReader& r, const json& obj, const std::string& at, const std::string& key) {
  const std::string where = at + "/" + key;
  const Eigen::Matrix4d T = r.Matrix(r.Key(obj, at, key.c_str()), where, 4, 4);
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 || R.determinant() < 0 ||
      (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() != 0)
    r.Fail(where, "not a rigid transform (rotation part not orthonormal, or last row not 0 0 0 1)");
  return T;
}

// timeshift_cam_imu and the sigma object's T_cam_imu and time-offset sigmas of `obj` (the results'
// top level, or one camera of a rig).
void ReadExtrinsicsSigmas(const JsonReader& r, const json& obj, const std::string& at, double* timeshift_s,
                          Eigen::Vector3d* sigma_t, Eigen::Vector3d* sigma_r, double* sigma_d) {
  *timeshift_s = r.FiniteNumber(r.Key(obj, at, "timeshift_cam_imu"), at + "/timeshift_cam_imu");
  const std::string s_at = at + "/sigma";
  const json& s = r.Key(obj, at, "sigma");
  *sigma_t = r.Vector(r.Key(s, s_at, "T_cam_imu_translation_m"), s_at + "/T_cam_imu_translation_m", 3);
  *sigma_r = r.Vector(r.Key(s, s_at, "T_cam_imu_rotation_rad"), s_at + "/T_cam_imu_rotation_rad", 3);
  *sigma_d = r.Number(r.Key(s, s_at, "timeshift_cam_imu_s"), s_at + "/timeshift_cam_imu_s");
}

// The "imu" object of `obj` (formats.md): accelerometer and gyroscope intrinsics.
ImuIntrinsics ReadImuIntrinsics(const JsonReader& r, const json& obj, const std::string& at) {
  const std::string a_at = at + "/imu/accelerometers", g_at = at + "/imu/gyroscopes";
  const json& imu = r.Key(obj, at, "imu");
  const json& acc = r.Key(imu, at + "/imu", "accelerometers");
  const json& gyr = r.Key(imu, at + "/imu", "gyroscopes");
  ImuIntrinsics x;
  x.M_a = r.Matrix(r.Key(acc, a_at, "M"), a_at + "/M", 3, 3);
  x.r_y = r.Vector(r.Key(acc, a_at, "ry_i"), a_at + "/ry_i", 3);
  x.r_z = r.Vector(r.Key(acc, a_at, "rz_i"), a_at + "/rz_i", 3);
  x.M_g = r.Matrix(r.Key(gyr, g_at, "M"), g_at + "/M", 3, 3);
  x.A = r.Matrix(r.Key(gyr, g_at, "A"), g_at + "/A", 3, 3);
  x.C_gyro_i = r.Matrix(r.Key(gyr, g_at, "C_gyro_i"), g_at + "/C_gyro_i", 3, 3);
  return x;
}


std::vector<ParameterEstimate> ReadParameters(const JsonReader& r, const json& obj, const std::string& at) {
  const json& parameters = r.Array(obj, at, "parameters");
  std::vector<ParameterEstimate> out;
  for (size_t i = 0; i < parameters.size(); ++i) {
    const std::string p_at = at + "/parameters/" + std::to_string(i);
    const json& p = parameters[i];
    ParameterEstimate e;
    e.name = r.String(r.Key(p, p_at, "name"), p_at + "/name");
    e.value = r.Vector(r.Key(p, p_at, "value"), p_at + "/value");
    e.sigma = r.Vector(r.Key(p, p_at, "sigma"), p_at + "/sigma");
    e.unit = r.String(r.Key(p, p_at, "unit"), p_at + "/unit");
    if (p.contains("sigma_clustered")) e.sigma_clustered = r.Vector(p["sigma_clustered"], p_at + "/sigma_clustered");
    out.push_back(std::move(e));
  }
  return out;
}

std::map<std::string, double> ReadNumbers(const JsonReader& r, const json& obj, const std::string& at) {
  if (!obj.is_object()) r.Fail(at, "expected an object of numbers");
  std::map<std::string, double> out;
  for (const auto& [key, value] : obj.items()) out[key] = r.Number(value, at + "/" + key);
  return out;
}

}  // namespace vical

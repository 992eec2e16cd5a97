#pragma once
// Reading vical's JSON files with nlohmann-json (inside core/pipeline only: the library is a
// private dependency): typed access whose errors name the file and the JSON pointer of the value
// ("results.json: /sigma/timeshift_cam_imu_s: expected a number or null").
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <map>
#include <string>
#include <vector>

#include "core/pipeline/report.h"
#include "core/util/error.h"

namespace vical {

// Parses a whole file; nesting deeper than 64 levels is refused before it costs memory (none of
// vical's formats goes beyond six). `what` names the expected format in that error.
nlohmann::json ParseJsonFile(const std::string& path, const std::string& what);

struct JsonReader {
  using json = nlohmann::json;
  const std::string& path;

// One key's place in the document, for errors: "/sigma/timeshift_cam_imu_s".

  [[noreturn]] void Fail(const std::string& where, const std::string& what) const {
    VICAL_THROW(path << ": " << (where.empty() ? "/" : where) << ": " << what);
  }
  const json& Key(const json& object, const std::string& where, const char* key) const {
    if (!object.is_object()) Fail(where, "expected an object");
    const auto it = object.find(key);
    if (it == object.end()) Fail(where + "/" + key, "missing");
    return *it;
  }
  // The array at object[key]; fails naming where/key when it is missing or not an array.
  const json& Array(const json& object, const std::string& where, const char* key) const {
    const json& v = Key(object, where, key);
    if (!v.is_array()) Fail(where + "/" + key, "expected an array");
    return v;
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

// Parts that results.json, comparison.json and discovery.json share (formats.md), read from `obj`
// at JSON pointer `at`; errors name the file and the pointer.
// The 4x4 rigid transform `key` (rotation orthonormal to 1e-6, last row 0 0 0 1).
Eigen::Matrix4d ReadRigidTransform(const JsonReader& r, const nlohmann::json& obj, const std::string& at,
                                   const std::string& key);
// timeshift_cam_imu and the sigma object's T_cam_imu and time-offset sigmas.
void ReadExtrinsicsSigmas(const JsonReader& r, const nlohmann::json& obj, const std::string& at, double* timeshift_s,
                          Eigen::Vector3d* sigma_t, Eigen::Vector3d* sigma_r, double* sigma_d);
// The "imu" object: accelerometer and gyroscope intrinsics.
ImuIntrinsics ReadImuIntrinsics(const JsonReader& r, const nlohmann::json& obj, const std::string& at);
// The "parameters" array: name, value, sigma, unit of each.
std::vector<ParameterEstimate> ReadParameters(const JsonReader& r, const nlohmann::json& obj, const std::string& at);
// An object of numbers (or nulls, read as NaN) by key.
std::map<std::string, double> ReadNumbers(const JsonReader& r, const nlohmann::json& obj, const std::string& at);

}  // namespace vical

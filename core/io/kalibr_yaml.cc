#include "core/util/atomic_file.h"
#include "core/io/kalibr_yaml.h"

#include <cmath>
#include <fstream>
#include <tuple>

#include "core/io/yaml_util.h"
#include "core/util/error.h"

namespace vical {
namespace {

Eigen::Matrix4d ReadMatrix4(const YamlDoc& doc, const YAML::Node& n, const std::string& what) {
  if (!n.IsSequence() || n.size() != 4) VICAL_THROW(Where(doc, n) << ": '" << what << "' must be a 4x4 matrix");
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r) {
    const auto row = ReadDoubles(doc, n[r], what, 4);
    for (int c = 0; c < 4; ++c) T(r, c) = row[c];
  }
  return T;
}

void EmitMatrix(YAML::Emitter& out, const Eigen::MatrixXd& M) {
  out << YAML::BeginSeq;
  for (int r = 0; r < M.rows(); ++r) {
    out << YAML::Flow << YAML::BeginSeq;
    for (int c = 0; c < M.cols(); ++c) out << M(r, c);
    out << YAML::EndSeq;
  }
  out << YAML::EndSeq;
}

void EmitVector(YAML::Emitter& out, const std::vector<double>& v) {
  out << YAML::Flow << YAML::BeginSeq;
  for (double x : v) out << x;
  out << YAML::EndSeq;
}

void WriteFile(const std::string& path, const YAML::Emitter& out) {
  WriteFileAtomically(path, std::string(out.c_str()) + "\n");
}

}  // namespace

std::vector<KalibrCamera> ReadKalibrCamchain(const std::string& path, bool require_intrinsics) {
  const YamlDoc doc = LoadYamlFile(path);
  if (!doc.root.IsMap() || doc.root.size() == 0)
    VICAL_THROW(path << ": a camchain must map camera names (cam0, cam1, ...) to camera entries");
  std::vector<KalibrCamera> cams;
  for (const auto& kv : doc.root) {
    KalibrCamera c;
    c.name = KeyOf(doc, kv.first);
    const YAML::Node& n = kv.second;
    const std::string ctx = "camera '" + c.name + "'";
    c.camera_model = ReadString(doc, Require(doc, n, "camera_model", ctx), "camera_model");
    if (require_intrinsics || n["intrinsics"])
      c.intrinsics = ReadDoubles(doc, Require(doc, n, "intrinsics", ctx), "intrinsics");
    c.distortion_model = ReadString(doc, Require(doc, n, "distortion_model", ctx), "distortion_model");
    if (require_intrinsics || n["distortion_coeffs"] || n["intrinsics"])
      c.distortion_coeffs = ReadDoubles(doc, Require(doc, n, "distortion_coeffs", ctx), "distortion_coeffs");
    std::tie(c.width, c.height) = ReadResolution(doc, Require(doc, n, "resolution", ctx), c.name + ".resolution");
    if (n["rostopic"]) c.rostopic = ReadString(doc, n["rostopic"], "rostopic");
    if (n["T_cam_imu"]) c.T_cam_imu = ReadMatrix4(doc, n["T_cam_imu"], "T_cam_imu");
    if (n["timeshift_cam_imu"]) c.timeshift_cam_imu = ReadDouble(doc, n["timeshift_cam_imu"], "timeshift_cam_imu");
    if (n["cam_overlaps"])
      for (double x : ReadDoubles(doc, n["cam_overlaps"], "cam_overlaps")) c.cam_overlaps.push_back(static_cast<int>(x));
    if (n["T_cn_cnm1"]) {
      if (cams.empty())
        VICAL_THROW(Where(doc, n["T_cn_cnm1"]) << ": camera '" << c.name
                                               << "' is the first camera: it has no camera n-1 for T_cn_cnm1");
      c.T_cn_cnm1 = ReadMatrix4(doc, n["T_cn_cnm1"], "T_cn_cnm1");
    }
    cams.push_back(std::move(c));
  }
  return cams;
}

KalibrImu ReadKalibrImu(const std::string& path) {
  const YamlDoc doc = LoadYamlFile(path);
  const YAML::Node& n = doc.root;
  const std::string ctx = "imu.yaml";
  KalibrImu imu;
  auto num = [&](const char* key) {
    const double v = ReadDouble(doc, Require(doc, n, key, ctx), key);
    if (!(v > 0)) VICAL_THROW(Where(doc, n[key]) << ": '" << key << "' must be positive, got " << v);
    return v;
  };
  imu.noise.accelerometer_noise_density = num("accelerometer_noise_density");
  imu.noise.accelerometer_random_walk = num("accelerometer_random_walk");
  imu.noise.gyroscope_noise_density = num("gyroscope_noise_density");
  imu.noise.gyroscope_random_walk = num("gyroscope_random_walk");
  imu.noise.update_rate = num("update_rate");
  // vical's own keys (Kalibr has none for the range): the clipping limits of the sensors.
  if (n["gyroscope_range"]) imu.noise.gyroscope_range = num("gyroscope_range");
  if (n["accelerometer_range"]) imu.noise.accelerometer_range = num("accelerometer_range");
  if (n["rostopic"]) imu.rostopic = ReadString(doc, n["rostopic"], "rostopic");
  return imu;
}

int KalibrTarget::GetCount(const std::string& key, int min, int max) const {
  const double v = Get(key);
  if (!(v >= min && v <= max && v == std::floor(v)))
    VICAL_THROW(path << ": target '" << target_type << "': " << key << " must be a whole number from " << min << " to "
                     << max << ", got " << v);
  return static_cast<int>(v);
}

double KalibrTarget::Get(const std::string& key) const {
  const auto it = values.find(key);
  if (it == values.end()) VICAL_THROW(path << ": target '" << target_type << "' is missing key '" << key << "'");
  return it->second;
}

KalibrTarget ReadKalibrTarget(const std::string& path) {
  const YamlDoc doc = LoadYamlFile(path);
  KalibrTarget t;
  t.path = path;
  t.target_type = ReadString(doc, Require(doc, doc.root, "target_type", "target.yaml"), "target_type");
  for (const auto& kv : doc.root) {
    const std::string key = KeyOf(doc, kv.first);
    if (key == "target_type") continue;
    if (kv.second.IsScalar()) {
      try {
        t.values[key] = kv.second.as<double>();
      } catch (const YAML::Exception&) {
        // Non-numeric keys (e.g. Kalibr's "tagFamily") are kept out of the numeric table.
      }
    }
  }
  return t;
}

KalibrCamera KalibrCameraOf(const std::string& name, const CameraModel& model) {
  KalibrCamera k;
  k.name = name;
  k.camera_model = model.projection_name();
  k.distortion_model = model.distortion_name();
  k.intrinsics = model.intrinsics();
  k.distortion_coeffs = model.distortion();
  k.width = model.width();
  k.height = model.height();
  return k;
}

void WriteKalibrCamchain(const std::string& path, const std::vector<KalibrCamera>& cameras) {
  YAML::Emitter out;
  out.SetDoublePrecision(15);
  out << YAML::BeginMap;
  for (const auto& c : cameras) {
    out << YAML::Key << c.name << YAML::Value << YAML::BeginMap;
    if (c.T_cam_imu) {
      out << YAML::Key << "T_cam_imu" << YAML::Value;
      EmitMatrix(out, *c.T_cam_imu);
    }
    if (c.T_cn_cnm1) {
      out << YAML::Key << "T_cn_cnm1" << YAML::Value;
      EmitMatrix(out, *c.T_cn_cnm1);
    }
    if (!c.cam_overlaps.empty()) {
      out << YAML::Key << "cam_overlaps" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (int k : c.cam_overlaps) out << k;
      out << YAML::EndSeq;
    }
    out << YAML::Key << "camera_model" << YAML::Value << c.camera_model;
    out << YAML::Key << "distortion_coeffs" << YAML::Value;
    EmitVector(out, c.distortion_coeffs);
    out << YAML::Key << "distortion_model" << YAML::Value << c.distortion_model;
    out << YAML::Key << "intrinsics" << YAML::Value;
    EmitVector(out, c.intrinsics);
    out << YAML::Key << "resolution" << YAML::Value << YAML::Flow << YAML::BeginSeq << c.width
        << c.height << YAML::EndSeq;
    if (!c.rostopic.empty()) out << YAML::Key << "rostopic" << YAML::Value << c.rostopic;
    if (c.timeshift_cam_imu) out << YAML::Key << "timeshift_cam_imu" << YAML::Value << *c.timeshift_cam_imu;
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
  WriteFile(path, out);
}

void WriteKalibrImu(const std::string& path, const KalibrImuResult& r) {
  YAML::Emitter out;
  out.SetDoublePrecision(15);
  out << YAML::BeginMap << YAML::Key << r.name << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "model" << YAML::Value << r.model;
  if (r.T_i_b) {
    out << YAML::Key << "T_i_b" << YAML::Value;
    EmitMatrix(out, *r.T_i_b);
  }
  if (r.time_offset) out << YAML::Key << "time_offset" << YAML::Value << *r.time_offset;
  out << YAML::Key << "accelerometer_noise_density" << YAML::Value << r.imu.noise.accelerometer_noise_density;
  out << YAML::Key << "accelerometer_random_walk" << YAML::Value << r.imu.noise.accelerometer_random_walk;
  out << YAML::Key << "gyroscope_noise_density" << YAML::Value << r.imu.noise.gyroscope_noise_density;
  out << YAML::Key << "gyroscope_random_walk" << YAML::Value << r.imu.noise.gyroscope_random_walk;
  out << YAML::Key << "update_rate" << YAML::Value << r.imu.noise.update_rate;
  if (!r.imu.rostopic.empty()) out << YAML::Key << "rostopic" << YAML::Value << r.imu.rostopic;
  out << YAML::Key << "accelerometers" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "M" << YAML::Value;
  EmitMatrix(out, r.accel_M);
  auto vec = [&](const char* k, const Eigen::Vector3d& v) {
    out << YAML::Key << k << YAML::Value;
    EmitVector(out, {v.x(), v.y(), v.z()});
  };
  vec("rx_i", r.rx_i);
  vec("ry_i", r.ry_i);
  vec("rz_i", r.rz_i);
  out << YAML::EndMap;
  out << YAML::Key << "gyroscopes" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "A" << YAML::Value;
  EmitMatrix(out, r.gyro_A);
  out << YAML::Key << "C_gyro_i" << YAML::Value;
  EmitMatrix(out, r.C_gyro_i);
  out << YAML::Key << "M" << YAML::Value;
  EmitMatrix(out, r.gyro_M);
  out << YAML::EndMap;
  out << YAML::EndMap << YAML::EndMap;
  WriteFile(path, out);
}

}  // namespace vical

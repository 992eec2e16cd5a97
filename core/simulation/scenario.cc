#include "core/simulation/scenario.h"

#include <cmath>
#include <filesystem>
#include <tuple>

#include "core/io/sensor_io.h"
#include "core/io/yaml_util.h"
#include "core/util/error.h"

namespace vical {
namespace {

// A 4x4 rigid transform.
Pose ReadTransform(const YamlDoc& doc, const YAML::Node& T, const std::string& what) {
  if (!T.IsSequence() || T.size() != 4) VICAL_THROW(Where(doc, T) << ": '" << what << "' must be a 4x4 matrix");
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r) {
    const auto row = ReadDoubles(doc, T[r], what, 4);
    for (int c = 0; c < 4; ++c) M(r, c) = row[c];
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
    VICAL_THROW(Where(doc, T) << ": '" << what << "' is not a rigid transform (rotation block not orthonormal)");
  return Pose::FromMatrix(M);
}

}  // namespace

Scenario LoadScenario(const std::string& path) {
  const YamlDoc doc = LoadYamlFile(path);
  const YAML::Node& root = doc.root;
  Scenario s;
  s.path = path;
  RejectUnknownKeys(doc, root,
                    {"schema_version", "duration_s", "seed", "imu", "more_imus", "camera", "more_cameras", "target", "truth",
                     "trajectory", "sensors"},
                    "the scenario");
  const int version = ReadInt(doc, Require(doc, root, "schema_version", "the scenario"), "schema_version");
  if (version != 1) VICAL_THROW(Where(doc, root["schema_version"]) << ": scenario schema_version " << version << " is not supported (1)");
  if (root["duration_s"]) s.duration_s = ReadDouble(doc, root["duration_s"], "duration_s");
  if (root["seed"]) s.seed = static_cast<uint64_t>(ReadInt(doc, root["seed"], "seed"));

  auto vec3 = [&](const YAML::Node& n, const std::string& what) {
    const auto v = ReadDoubles(doc, n, what, 3);
    return Eigen::Vector3d(v[0], v[1], v[2]);
  };
  // An IMU block: model, noise densities, biases and intrinsics (`imu:` and each of `more_imus:`);
  // `require_noise`: the densities must be given (the first IMU's; a further one's default to them).
  auto read_imu = [&](const YAML::Node& imu, const std::string& what, bool require_noise, ScenarioImu* out) {
    if (imu["model"]) out->imu_model = ReadString(doc, imu["model"], what + ".model");
    struct Density {
      const char* key;
      double* value;
    } densities[] = {{"accelerometer_noise_density", &out->noise.accelerometer_noise_density},
                     {"accelerometer_random_walk", &out->noise.accelerometer_random_walk},
                     {"gyroscope_noise_density", &out->noise.gyroscope_noise_density},
                     {"gyroscope_random_walk", &out->noise.gyroscope_random_walk}};
    for (const Density& d : densities) {
      if (require_noise) *d.value = ReadDouble(doc, Require(doc, imu, d.key, "'" + what + "'"), d.key);
      else if (imu[d.key]) *d.value = ReadDouble(doc, imu[d.key], what + "." + d.key);
    }
    if (imu["gyro_bias"]) out->gyro_bias = vec3(imu["gyro_bias"], what + ".gyro_bias");
    if (imu["accel_bias"]) out->accel_bias = vec3(imu["accel_bias"], what + ".accel_bias");
    if (const YAML::Node in = imu["intrinsics"]) {
      RejectUnknownKeys(doc, in, {"accel_M", "gyro_M", "C_gyro_i", "A", "ry_i", "rz_i"}, "'" + what + ".intrinsics'");
      auto mat3 = [&](const char* key, Eigen::Matrix3d* M) {
        const YAML::Node n = in[key];
        if (!n) return;
        if (!n.IsSequence() || n.size() != 3)
          VICAL_THROW(Where(doc, n) << ": '" << what << ".intrinsics." << key << "' must be a 3x3 matrix");
        for (int r = 0; r < 3; ++r) {
          const auto row = ReadDoubles(doc, n[r], what + ".intrinsics." + key, 3);
          for (int c = 0; c < 3; ++c) (*M)(r, c) = row[c];
        }
      };
      auto& x = out->intrinsics;
      mat3("accel_M", &x.M_a);
      mat3("gyro_M", &x.M_g);
      mat3("C_gyro_i", &x.C_gyro_i);
      mat3("A", &x.A);
      if (in["ry_i"]) x.r_y = vec3(in["ry_i"], what + ".intrinsics.ry_i");
      if (in["rz_i"]) x.r_z = vec3(in["rz_i"], what + ".intrinsics.rz_i");
      for (const Eigen::Matrix3d* M : {&x.M_a, &x.M_g})
        if (M->topRightCorner<1, 2>().norm() + std::abs((*M)(1, 2)) > 0)
          VICAL_THROW(Where(doc, in) << ": accel_M and gyro_M are lower triangular (zeros above the diagonal)");
      if ((x.C_gyro_i.transpose() * x.C_gyro_i - Eigen::Matrix3d::Identity()).norm() > 1e-6 || x.C_gyro_i.determinant() < 0)
        VICAL_THROW(Where(doc, in["C_gyro_i"]) << ": '" << what << ".intrinsics.C_gyro_i' is not a rotation matrix");
    }
  };
  const YAML::Node imu = Require(doc, root, "imu", "the scenario");
  RejectUnknownKeys(doc, imu, {"rate_hz", "model", "accelerometer_noise_density", "accelerometer_random_walk",
                               "gyroscope_noise_density", "gyroscope_random_walk", "gyro_bias", "accel_bias",
                               "intrinsics"}, "'imu'");
  if (imu["rate_hz"]) s.imu_rate_hz = ReadDouble(doc, imu["rate_hz"], "imu.rate_hz");
  {
    ScenarioImu first;
    read_imu(imu, "imu", true, &first);
    s.imu_model = first.imu_model;
    s.noise = first.noise;
    s.gyro_bias = first.gyro_bias;
    s.accel_bias = first.accel_bias;
    s.imu_intrinsics = first.intrinsics;
  }
  s.noise.update_rate = s.imu_rate_hz;
  if (const YAML::Node more = root["more_imus"]) {
    if (!more.IsSequence()) VICAL_THROW(Where(doc, more) << ": 'more_imus' must be a list of IMUs");
    for (const auto& m : more) {
      const std::string what = "more_imus[" + std::to_string(s.more_imus.size()) + "]";
      RejectUnknownKeys(doc, m, {"T_i_b", "time_offset_s", "model", "accelerometer_noise_density",
                                 "accelerometer_random_walk", "gyroscope_noise_density", "gyroscope_random_walk",
                                 "gyro_bias", "accel_bias", "intrinsics"},
                        "'" + what + "'");
      ScenarioImu x;
      x.name = "imu" + std::to_string(s.more_imus.size() + 1);
      x.noise = s.noise;
      read_imu(m, what, false, &x);
      x.T_i_b = ReadTransform(doc, Require(doc, m, "T_i_b", "'" + what + "'"), what + ".T_i_b");
      if (m["time_offset_s"]) x.time_offset_s = ReadDouble(doc, m["time_offset_s"], what + ".time_offset_s");
      s.more_imus.push_back(std::move(x));
    }
  }

  const YAML::Node cam = Require(doc, root, "camera", "the scenario");
  RejectUnknownKeys(doc, cam, {"rate_hz", "camera_model", "intrinsics", "distortion_model", "distortion_coeffs",
                               "resolution", "pixel_noise_px", "render_images", "render_blur_px", "exposure_s",
                               "render_supersampling", "render_noise", "render_light_gradient", "render_vignetting", "render_hot_pixels", "renderer",
                               "render_white", "render_black", "render_hot_level",
                               "camchain_intrinsics", "camchain_distortion_coeffs"},
                    "'camera'");
  if (cam["rate_hz"]) s.camera_rate_hz = ReadDouble(doc, cam["rate_hz"], "camera.rate_hz");
  if (cam["pixel_noise_px"]) s.pixel_noise_px = ReadDouble(doc, cam["pixel_noise_px"], "camera.pixel_noise_px");
  if (cam["render_images"]) s.render_images = ReadBool(doc, cam["render_images"], "camera.render_images");
  if (cam["render_blur_px"]) s.render_blur_px = ReadDouble(doc, cam["render_blur_px"], "camera.render_blur_px");
  if (cam["exposure_s"]) s.exposure_s = ReadDouble(doc, cam["exposure_s"], "camera.exposure_s");
  if (cam["render_supersampling"])
    s.render_supersampling = static_cast<int>(ReadDouble(doc, cam["render_supersampling"], "camera.render_supersampling"));
  if (cam["render_noise"]) s.render_noise = ReadDouble(doc, cam["render_noise"], "camera.render_noise");
  if (cam["render_light_gradient"]) {
    const auto g = ReadDoubles(doc, cam["render_light_gradient"], "camera.render_light_gradient", 2);
    s.render_light_gradient = Eigen::Vector2d(g[0], g[1]);
  }
  if (cam["render_vignetting"]) s.render_vignetting = ReadDouble(doc, cam["render_vignetting"], "camera.render_vignetting");
  if (cam["render_hot_level"]) s.render_hot_level = ReadDouble(doc, cam["render_hot_level"], "camera.render_hot_level");
  if (!(s.render_hot_level >= 0 && s.render_hot_level <= 255))
    VICAL_THROW(Where(doc, cam) << ": camera.render_hot_level is a grey level from 0 to 255");
  if (cam["render_white"]) s.render_white = ReadDouble(doc, cam["render_white"], "camera.render_white");
  if (cam["render_black"]) s.render_black = ReadDouble(doc, cam["render_black"], "camera.render_black");
  if (!(s.render_black >= 0 && s.render_white > s.render_black && s.render_white < 1000))
    VICAL_THROW(Where(doc, cam) << ": camera.render_black and render_white are grey levels with 0 <= black < white < 1000");
  if (cam["renderer"]) s.renderer = ReadString(doc, cam["renderer"], "camera.renderer");
  if (cam["render_hot_pixels"]) s.render_hot_pixels = ReadDouble(doc, cam["render_hot_pixels"], "camera.render_hot_pixels");
  if (!(s.render_hot_pixels >= 0 && s.render_hot_pixels < 0.1))
    VICAL_THROW(Where(doc, cam) << ": camera.render_hot_pixels is a fraction of the pixels, from 0 to 0.1");
  if (s.exposure_s < 0 || s.render_supersampling < 1 || s.render_noise < 0 || s.render_blur_px < 0)
    VICAL_THROW(Where(doc, cam) << ": camera.exposure_s, render_blur_px and render_noise must not be negative, "
                                   "render_supersampling at least 1");
  s.camera.name = "cam0";
  s.camera.camera_model = ReadString(doc, Require(doc, cam, "camera_model", "'camera'"), "camera_model");
  s.camera.intrinsics = ReadDoubles(doc, Require(doc, cam, "intrinsics", "'camera'"), "intrinsics");
  s.camera.distortion_model = ReadString(doc, Require(doc, cam, "distortion_model", "'camera'"), "distortion_model");
  s.camera.distortion_coeffs = ReadDoubles(doc, Require(doc, cam, "distortion_coeffs", "'camera'"), "distortion_coeffs");
  if (cam["camchain_intrinsics"])
    s.camchain_intrinsics = ReadDoubles(doc, cam["camchain_intrinsics"], "camera.camchain_intrinsics",
                                        static_cast<int>(s.camera.intrinsics.size()));
  if (cam["camchain_distortion_coeffs"])
    s.camchain_distortion_coeffs = ReadDoubles(doc, cam["camchain_distortion_coeffs"], "camera.camchain_distortion_coeffs",
                                               static_cast<int>(s.camera.distortion_coeffs.size()));
  std::tie(s.camera.width, s.camera.height) =
      ReadResolution(doc, Require(doc, cam, "resolution", "'camera'"), "camera.resolution");

  const YAML::Node tgt = Require(doc, root, "target", "the scenario");
  s.target.path = path;
  s.target.target_type = ReadString(doc, Require(doc, tgt, "target_type", "'target'"), "target_type");
  for (const auto& kv : tgt) {
    const std::string k = KeyOf(doc, kv.first);
    if (k != "target_type") s.target.values[k] = ReadDouble(doc, kv.second, "target." + k);
  }

  const YAML::Node truth = Require(doc, root, "truth", "the scenario");
  RejectUnknownKeys(doc, truth, {"T_cam_imu", "timeshift_cam_imu", "gravity_target", "timeshift_drift", "line_delay",
                                 "target_scale"},
                    "'truth'");
  if (truth["timeshift_drift"]) s.timeshift_drift = ReadDouble(doc, truth["timeshift_drift"], "truth.timeshift_drift");
  if (truth["line_delay"]) s.line_delay_s = ReadDouble(doc, truth["line_delay"], "truth.line_delay");
  if (truth["target_scale"]) s.target_scale = ReadDouble(doc, truth["target_scale"], "truth.target_scale");
  if (!(s.target_scale > 0)) VICAL_THROW(Where(doc, truth["target_scale"]) << ": 'truth.target_scale' must be positive");
  if (std::abs(s.timeshift_drift) >= 0.01 || std::abs(s.line_delay_s) >= 1e-3)
    VICAL_THROW(Where(doc, truth) << ": truth.timeshift_drift must be below 0.01 s/s and truth.line_delay below 1 ms/row");
  s.T_cam_imu = ReadTransform(doc, Require(doc, truth, "T_cam_imu", "'truth'"), "truth.T_cam_imu");
  if (const YAML::Node d = truth["timeshift_cam_imu"]) {
    s.timeshifts_cam_imu_s = d.IsSequence() ? ReadDoubles(doc, d, "truth.timeshift_cam_imu")
                                            : std::vector<double>{ReadDouble(doc, d, "truth.timeshift_cam_imu")};
    if (s.timeshifts_cam_imu_s.empty()) VICAL_THROW(Where(doc, d) << ": 'truth.timeshift_cam_imu' is empty");
  }
  if (truth["gravity_target"]) s.gravity_target = vec3(truth["gravity_target"], "truth.gravity_target");

  if (const YAML::Node more = root["more_cameras"]) {
    if (!more.IsSequence()) VICAL_THROW(Where(doc, more) << ": 'more_cameras' must be a list of cameras");
    for (const auto& m : more) {
      const std::string what = "more_cameras[" + std::to_string(s.more_cameras.size()) + "]";
      RejectUnknownKeys(doc, m, {"T_cam_imu", "timeshift_from_first_s", "line_delay", "camera_model", "intrinsics",
                                 "distortion_model", "distortion_coeffs", "resolution", "render_noise"},
                        "'" + what + "'");
      ScenarioCamera c;
      c.camera = s.camera;
      c.camera.name = "cam" + std::to_string(s.more_cameras.size() + 1);
      c.T_cam_imu = ReadTransform(doc, Require(doc, m, "T_cam_imu", "'" + what + "'"), what + ".T_cam_imu");
      if (m["timeshift_from_first_s"])
        c.timeshift_from_first_s = ReadDouble(doc, m["timeshift_from_first_s"], what + ".timeshift_from_first_s");
      if (m["line_delay"]) {
        c.line_delay_s = ReadDouble(doc, m["line_delay"], what + ".line_delay");
        if (std::abs(*c.line_delay_s) >= 1e-3) VICAL_THROW(Where(doc, m["line_delay"]) << ": '" << what << ".line_delay' must be below 1 ms/row");
      }
      if (m["render_noise"]) {
        c.render_noise = ReadDouble(doc, m["render_noise"], what + ".render_noise");
        if (*c.render_noise < 0) VICAL_THROW(Where(doc, m["render_noise"]) << ": '" << what << ".render_noise' must not be negative");
      }
      if (m["camera_model"]) c.camera.camera_model = ReadString(doc, m["camera_model"], what + ".camera_model");
      if (m["intrinsics"]) c.camera.intrinsics = ReadDoubles(doc, m["intrinsics"], what + ".intrinsics");
      if (m["distortion_model"]) c.camera.distortion_model = ReadString(doc, m["distortion_model"], what + ".distortion_model");
      if (m["distortion_coeffs"]) c.camera.distortion_coeffs = ReadDoubles(doc, m["distortion_coeffs"], what + ".distortion_coeffs");
      if (m["resolution"]) std::tie(c.camera.width, c.camera.height) = ReadResolution(doc, m["resolution"], what + ".resolution");
      s.more_cameras.push_back(std::move(c));
    }
  }

  if (const YAML::Node tr = root["trajectory"]) {
    RejectUnknownKeys(doc, tr, {"distance_m", "translation_amplitude_m", "rotation_amplitude_deg", "frequencies_hz", "seed",
                                "vary_per_trial", "poses_csv", "spline_knots_per_second", "rests", "rest_ramp_s"},
                      "'trajectory'");
    auto& t = s.trajectory;
    if (tr["poses_csv"]) {
      const std::filesystem::path csv(ReadString(doc, tr["poses_csv"], "trajectory.poses_csv"));
      t.poses_csv = csv.is_absolute() ? csv.string() : (std::filesystem::path(path).parent_path() / csv).string();
    }
    if (tr["spline_knots_per_second"])
      t.spline_knots_per_second = ReadDouble(doc, tr["spline_knots_per_second"], "trajectory.spline_knots_per_second");
    if (tr["distance_m"]) t.distance_m = ReadDouble(doc, tr["distance_m"], "trajectory.distance_m");
    if (tr["translation_amplitude_m"]) t.translation_amplitude_m = vec3(tr["translation_amplitude_m"], "trajectory.translation_amplitude_m");
    if (tr["rotation_amplitude_deg"]) t.rotation_amplitude_deg = vec3(tr["rotation_amplitude_deg"], "trajectory.rotation_amplitude_deg");
    if (tr["frequencies_hz"]) t.frequencies_hz = ReadDoubles(doc, tr["frequencies_hz"], "trajectory.frequencies_hz");
    if (tr["seed"]) t.seed = static_cast<uint64_t>(ReadInt(doc, tr["seed"], "trajectory.seed"));
    if (tr["vary_per_trial"]) t.vary_per_trial = ReadBool(doc, tr["vary_per_trial"], "trajectory.vary_per_trial");
    if (tr["rest_ramp_s"]) t.rest_ramp_s = ReadDouble(doc, tr["rest_ramp_s"], "trajectory.rest_ramp_s");
    if (const YAML::Node r = tr["rests"]) {
      if (!r.IsSequence()) VICAL_THROW(Where(doc, r) << ": trajectory.rests must be a list of [at_s, duration_s]");
      for (size_t k = 0; k < r.size(); ++k) {
        const auto v = ReadDoubles(doc, r[k], "trajectory.rests[" + std::to_string(k) + "]", 2);
        t.rests.push_back({v[0], v[1]});
      }
    }
    if (!(t.rest_ramp_s > 0)) VICAL_THROW(Where(doc, tr) << ": trajectory.rest_ramp_s must be positive");
    double end = -1e300;
    for (const auto& rest : t.rests) {
      if (!(rest.duration_s > 0) || rest.at_s - t.rest_ramp_s < end)
        VICAL_THROW(Where(doc, tr["rests"]) << ": trajectory.rests: each rest needs a positive duration and must begin "
                                               "after the previous one's ramp (rest_ramp_s) ended");
      end = rest.at_s + rest.duration_s + t.rest_ramp_s;
    }
    if (!t.rests.empty() && !t.poses_csv.empty())
      VICAL_THROW(Where(doc, tr) << ": trajectory.rests need the sinusoid trajectory, not a poses_csv");
  }
  if (s.trajectory.vary_per_trial && !s.trajectory.poses_csv.empty())
    VICAL_THROW(path << ": trajectory.vary_per_trial needs the sinusoid trajectory; it cannot vary a poses_csv");
  if (s.render_images && (s.line_delay_s != 0 || s.target_scale != 1 || !s.camchain_intrinsics.empty() ||
                          !s.camchain_distortion_coeffs.empty()))
    VICAL_THROW(path << ": the renderer supports neither a rolling shutter (truth.line_delay), a scaled target "
                        "(truth.target_scale) nor a camchain other than the true camera (camera.camchain_*); "
                        "simulate corners instead (camera.render_images: false)");
  if (const YAML::Node sensors = root["sensors"]) {
    if (!sensors.IsSequence()) VICAL_THROW(Where(doc, sensors) << ": 'sensors' must be a list of sensor streams");
    for (const auto& n : sensors) {
      const std::string what = "sensors[" + std::to_string(s.sensors.size()) + "]";
      RejectUnknownKeys(doc, n, {"type", "rate_hz", "config", "truth"}, "'" + what + "'");
      ScenarioSensor x;
      x.type = ReadString(doc, Require(doc, n, "type", "'" + what + "'"), what + ".type");
      if (n["rate_hz"]) x.rate_hz = ReadDouble(doc, n["rate_hz"], what + ".rate_hz");
      if (!(x.rate_hz > 0)) VICAL_THROW(Where(doc, n) << ": " << what << ".rate_hz must be positive");
      if (n["config"]) x.config = SensorConfigFromYaml(doc, n["config"], what + ".config");
      if (n["truth"]) x.truth = SensorConfigFromYaml(doc, n["truth"], what + ".truth");
      x.config.path = x.truth.path = path;
      s.sensors.push_back(std::move(x));
    }
  }
  if (!(s.duration_s > 2)) VICAL_THROW(path << ": duration_s must be more than 2 s");
  if (!(s.imu_rate_hz > 0) || !(s.camera_rate_hz > 0)) VICAL_THROW(path << ": rates must be positive");
  return s;
}

KalibrCamera CamchainCamera(const Scenario& sc) {
  KalibrCamera c = sc.camera;
  if (!sc.camchain_intrinsics.empty()) c.intrinsics = sc.camchain_intrinsics;
  if (!sc.camchain_distortion_coeffs.empty()) c.distortion_coeffs = sc.camchain_distortion_coeffs;
  return c;
}

}  // namespace vical

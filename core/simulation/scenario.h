#pragma once
// Simulation scenarios (YAML, schema_version 1): a smooth trajectory in front of a target, the
// sensors, their noise and the true calibration. `vical simulate` turns one into a dataset folder.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/estimator/models.h"
#include "core/geometry/pose.h"
#include "core/io/kalibr_yaml.h"

namespace vical {

// IMU trajectory T_target_imu(t) = (R_base Exp(phi(t)), p0 + dp(t)), each component of phi and
// dp a sum of sinusoids; R_base and p0 put the camera `distance_m` in front of the target centre,
// looking at it, at phi = 0. Or, with `poses_csv`, a user-given trajectory: timestamped poses
// T_target_imu ("t [s], p_x, p_y, p_z [m], q_x, q_y, q_z, q_w") through which an order-6 spline
// is fitted; the sensors then follow that spline.
struct TrajectoryOptions {
  std::string poses_csv;                  // user-given trajectory (path relative to the scenario)
  double spline_knots_per_second = 50.0;  // knot rate of the spline through the given poses
  double distance_m = 1.0;
  Eigen::Vector3d translation_amplitude_m = Eigen::Vector3d(0.25, 0.2, 0.15);
  Eigen::Vector3d rotation_amplitude_deg = Eigen::Vector3d(25, 25, 25);
  std::vector<double> frequencies_hz = {0.21, 0.47, 0.83};  // one sinusoid each, amplitudes 1/(j+1)
  uint64_t seed = 7;  // phases (the trajectory is the same for every noise seed)
  // Trial i of a study uses phase seed `seed + i`: a different motion per trial (repeatability over
  // recordings, as in Table IV of the 2017 paper) instead of new noise on one motion.
  bool vary_per_trial = false;
  // Rests: the motion pauses for `duration_s` from `at_s` (seconds of the recording), slowing down
  // and starting again over ramp_s either side (a quintic smooth step, so that acceleration and
  // angular acceleration stay continuous): a rig held still, whose images have no motion blur
  // (the direct error's PSF is estimated from them). Each rest holds the pose the motion had
  // reached: different rests, different views. The sinusoid trajectory only.
  struct Rest {
    double at_s = 0, duration_s = 0;
  };
  std::vector<Rest> rests;
  double rest_ramp_s = 0.4;
};

// A rig's further camera (cam1, cam2, ... in order): its true extrinsics and clock, its lens the
// first camera's unless given.
struct ScenarioCamera {
  KalibrCamera camera;  // name camN; written to camchain.yaml as it is (the true lens)
  Pose T_cam_imu;
  // Its time offset minus the first camera's: 0 for cameras triggered together (same stamps).
  double timeshift_from_first_s = 0;
  std::optional<double> line_delay_s;  // its rolling shutter [s/row]; default: truth.line_delay
  std::optional<double> render_noise;  // its images' noise [grey levels]; default: camera.render_noise
};

// A rig's further IMU (imu1, imu2, ... in order), rigidly mounted on the first: the same rate,
// its own model, intrinsics, noise, biases and clock.
struct ScenarioImu {
  std::string name;  // imuN
  std::string imu_model = "basic";
  ImuIntrinsics intrinsics;
  ImuNoise noise;  // densities; update_rate the first IMU's
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero(), accel_bias = Eigen::Vector3d::Zero();
  Pose T_i_b;                // first IMU's coordinates -> this IMU's
  double time_offset_s = 0;  // its clock: t_imu0 = t_i + time_offset
};

// A stream of a sensor plugin (`sensors:`): which plugin, its rate, the configuration written to
// its sensor.yaml (what the estimator is told: noise, ...) and the truth its samples are simulated
// with (the same keys the plugin reads; its values override `config`'s, and `time_offset` is the
// stream's clock: t_imu = t_sensor + time_offset). Named <the plugin's stream prefix><n>.
struct ScenarioSensor {
  std::string type;
  double rate_hz = 100;
  SensorConfig config, truth;
};

struct Scenario {
  std::string path;
  double duration_s = 60;
  double imu_rate_hz = 200;
  ImuNoise noise;  // densities; update_rate = imu_rate_hz
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero(), accel_bias = Eigen::Vector3d::Zero();
  double camera_rate_hz = 20;
  KalibrCamera camera;
  double pixel_noise_px = 0.5;
  // Write rendered images (mav0/cam0/data/<t>.png) instead of corners.csv: the dataset is then
  // calibrated from detections, as a recording would be (core/simulation/render.h; blur in pixels,
  // two grey levels of noise). pixel_noise_px then applies only to the in-memory corners.
  bool render_images = false;
  double render_blur_px = 0.5;       // Gaussian blur (defocus) [px]
  double exposure_s = 0;             // motion blur: the image integrates the motion over this time,
                                     // centred on the frame's timestamp
  int render_supersampling = 2;      // n x n samples per pixel (and n^2 instants over the exposure)
  double render_noise = 2.0;         // grey levels
  Eigen::Vector2d render_light_gradient = Eigen::Vector2d::Zero();  // RenderOptions::light_gradient_x/y
  double render_vignetting = 0;
  // The print's grey levels in full light (above 255: an overexposed camera, whose white clips).
  double render_white = 230, render_black = 20;
  // Hot pixels: this fraction of the sensor's pixels (the same ones in every image, chosen by the
  // scenario's seed: HotPixels) read render_hot_level whatever they see (255: full white, which
  // a saturation threshold catches; below it only a robust loss does).
  double render_hot_pixels = 0;
  double render_hot_level = 255;
  // The renderer (PluginRegistry::AddImageRenderer): empty, render.h's supersampled one; "direct",
  // the direct camera error's image formation.
  std::string renderer;
  // The intrinsics written to camchain.yaml (and given to the estimator): a stale calibration.
  // Empty: the true ones (camera.intrinsics, camera.distortion_coeffs).
  std::vector<double> camchain_intrinsics, camchain_distortion_coeffs;
  KalibrTarget target;
  Pose T_cam_imu;
  std::vector<ScenarioCamera> more_cameras;  // a rig: cameras beside the first (`more_cameras:`)
  std::vector<ScenarioImu> more_imus;        // a rig: IMUs beside the first (`more_imus:`)
  std::vector<ScenarioSensor> sensors;       // streams of sensor plugins (`sensors:`)
  // Camera-side effects of the truth (../shared/formats.md), neutral by default:
  double timeshift_drift = 0;  // [s/s] t_imu = t_cam + timeshift_cam_imu + drift (t_cam - t_cam_first)
  double line_delay_s = 0;     // [s/row] rolling shutter: row v exposed at t_cam + line_delay (v - height/2)
  double target_scale = 1;     // the printed target is target.yaml's scaled by this
  std::vector<double> timeshifts_cam_imu_s = {0.0};  // trial i uses entry i mod size
  Eigen::Vector3d gravity_target = Eigen::Vector3d(0, 9.80655, 0);
  std::string imu_model = "basic";
  ImuIntrinsics imu_intrinsics;  // true intrinsics (ideal by default)
  TrajectoryOptions trajectory;
  uint64_t seed = 1;  // noise seed of trial 0
};

Scenario LoadScenario(const std::string& path);
// The camera as written to camchain.yaml: the true one with camchain_intrinsics and
// camchain_distortion_coeffs where given.
KalibrCamera CamchainCamera(const Scenario& scenario);

}  // namespace vical

#pragma once
// The rendered rig the streaming and ingest benchmarks share: 40 views of the 6x6 AprilGrid through
// EuRoC's cam0 model (752x480, slight blur and noise) written once as PNGs, and an ASL folder that
// lists them cyclically for each camera at 20 Hz with a still IMU beside them. Header-only: each
// benchmark is one translation unit.
#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/io/asl_writer.h"
#include "core/io/kalibr_yaml.h"
#include "core/simulation/render.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/targets/grid_targets.h"

namespace vical::bench {

namespace fs = std::filesystem;

inline PinholeCamera EurocCam0() {
  return PinholeCamera({458.654, 457.296, 367.215, 248.375}, "radtan",
                       {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}, 752, 480);
}

// 0.png .. 39.png in `images` (kept if already there).
inline void WriteRenderedViews(const fs::path& images) {
  if (fs::exists(images / "39.png")) return;
  fs::create_directories(images);
  const PinholeCamera cam = EurocCam0();
  const AprilGridTarget grid(6, 6, 0.088, 0.3);
  const PixelRays rays = ComputePixelRays(cam);
  for (int k = 0; k < 40; ++k) {
    RenderOptions o;
    o.blur_sigma_px = 0.7;
    o.noise_sigma = 2.0;
    const double a = 2 * M_PI * k / 40;
    const Pose T = TargetFacingCamera(grid, Eigen::Vector3d(0.1 * std::cos(a), 0.06 * std::sin(a), 0.7 + 0.15 * std::sin(2 * a)),
                                      0.35 * Eigen::Vector3d(std::cos(a), std::sin(a), 0.1).normalized());
    const RenderedImage img = RenderTarget(rays, grid, T, o);
    cv::imwrite((images / (std::to_string(k) + ".png")).string(),
                cv::Mat(img.height, img.width, CV_8UC1, const_cast<uint8_t*>(img.pixels.data())));
  }
}

// An ASL folder `dir` with `cameras` cameras of `frames` frames each (cam c offset by c ms and by
// 7c views), an IMU at `imu_rate_hz` spanning them, and the Kalibr YAML files (with rostopic keys).
inline void WriteRig(const fs::path& dir, const fs::path& images, int cameras, int frames, double imu_rate_hz) {
  const int64_t t0 = 1'000'000'000'000;
  std::vector<KalibrCamera> cams;
  const PinholeCamera model = EurocCam0();
  for (int c = 0; c < cameras; ++c) {
    const std::string name = "cam" + std::to_string(c);
    fs::create_directories(dir / "mav0" / name);
    fs::create_directory_symlink(images, dir / "mav0" / name / "data");
    std::ofstream list(dir / "mav0" / name / "data.csv");
    list << "#timestamp [ns],filename\n";
    for (int i = 0; i < frames; ++i) list << t0 + i * 50'000'000LL + c * 1'000'000 << "," << (i + 7 * c) % 40 << ".png\n";
    KalibrCamera kc;
    kc.name = name;
    kc.camera_model = "pinhole";
    kc.distortion_model = "radtan";
    kc.intrinsics = model.intrinsics();
    kc.distortion_coeffs = model.distortion();
    kc.width = 752;
    kc.height = 480;
    kc.rostopic = "/" + name + "/image_raw";
    cams.push_back(kc);
  }
  fs::create_directories(dir / "mav0" / "imu0");
  std::ofstream imu(dir / "mav0" / "imu0" / "data.csv");
  imu << "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";
  const int64_t dt = static_cast<int64_t>(1e9 / imu_rate_hz);
  const int64_t span = static_cast<int64_t>(frames) * 50'000'000LL + 50'000'000LL;
  for (int64_t t = t0 - 25'000'000; t <= t0 + span; t += dt) imu << t << ",0.01,0.02,0.03,0.1,0.2,9.81\n";
  WriteKalibrCamchain((dir / "camchain.yaml").string(), cams);
  std::ofstream(dir / "imu.yaml") << "accelerometer_noise_density: 2.0e-3\naccelerometer_random_walk: 3.0e-3\n"
                                     "gyroscope_noise_density: 1.7e-4\ngyroscope_random_walk: 1.9e-5\nupdate_rate: "
                                  << imu_rate_hz << "\nrostopic: /imu0\n";
  KalibrTarget t;
  t.target_type = "aprilgrid";
  t.values = {{"tagRows", 6}, {"tagCols", 6}, {"tagSize", 0.088}, {"tagSpacing", 0.3}};
  WriteKalibrTarget((dir / "target.yaml").string(), t);
}

}  // namespace vical::bench

// Live ingest headroom (issue target: keep up with two 752x480 cameras at 20 Hz and a 400 Hz IMU
// with detection running). A 20 s recording (40 rendered AprilGrid views cycled on cam0 and cam1,
// a 400 Hz IMU) is published over memq:// at `speed` times real time into an IngestSession that
// logs every message, detects in its workers and makes live estimates every 5 s. Counters: the
// share of images detected live (1: it kept up; the log always holds every image) and the wall
// time. The headroom is the largest speed that still detects every image.
//   build/bench/vical_bench_ingest
#include <benchmark/benchmark.h>
#include <lcm/lcm-cpp.hpp>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "core/io/asl_writer.h"
#include "core/io/kalibr_yaml.h"
#include "core/simulation/render.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/lcm/ingest.h"
#include "plugins/lcm/publish.h"
#include "plugins/lcm/register_lcm.h"
#include "plugins/register_builtins.h"
#include "plugins/targets/grid_targets.h"

namespace {

using namespace vical;
namespace fs = std::filesystem;

const fs::path kRoot = fs::temp_directory_path() / "vical_bench_ingest";

fs::path MakeRecording() {
  const fs::path dir = kRoot / "asl";
  if (fs::exists(dir / "done")) return dir;
  fs::remove_all(dir);
  PinholeCamera cam({458.654, 457.296, 367.215, 248.375}, "radtan", {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05},
                    752, 480);
  const AprilGridTarget grid(6, 6, 0.088, 0.3);
  const fs::path images = dir / "images";
  fs::create_directories(images);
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
  const int64_t t0 = 1'000'000'000'000;
  std::vector<KalibrCamera> cams;
  for (int c = 0; c < 2; ++c) {
    const std::string name = "cam" + std::to_string(c);
    fs::create_directories(dir / "mav0" / name);
    fs::create_symlink(images, dir / "mav0" / name / "data");
    std::ofstream list(dir / "mav0" / name / "data.csv");
    for (int i = 0; i < 400; ++i) list << t0 + i * 50'000'000LL + c * 1'000'000 << "," << (i + 7 * c) % 40 << ".png\n";
    KalibrCamera kc;
    kc.name = name;
    kc.camera_model = "pinhole";
    kc.distortion_model = "radtan";
    kc.intrinsics = cam.intrinsics();
    kc.distortion_coeffs = cam.distortion();
    kc.width = 752;
    kc.height = 480;
    cams.push_back(kc);
  }
  fs::create_directories(dir / "mav0" / "imu0");
  std::ofstream imu(dir / "mav0" / "imu0" / "data.csv");
  for (int i = 0; i < 8000; ++i) imu << t0 + i * 2'500'000LL << ",0.01,0.02,0.03,0.1,0.2,9.81\n";
  WriteKalibrCamchain((dir / "camchain.yaml").string(), cams);
  std::ofstream(dir / "imu.yaml") << "accelerometer_noise_density: 2.0e-3\naccelerometer_random_walk: 3.0e-3\n"
                                     "gyroscope_noise_density: 1.7e-4\ngyroscope_random_walk: 1.9e-5\nupdate_rate: 400.0\n";
  KalibrTarget t;
  t.target_type = "aprilgrid";
  t.values = {{"tagRows", 6}, {"tagCols", 6}, {"tagSize", 0.088}, {"tagSpacing", 0.3}};
  WriteKalibrTarget((dir / "target.yaml").string(), t);
  std::ofstream(dir / "done") << "";
  return dir;
}

void BM_IngestTwoCameras(benchmark::State& state) {
  const double speed = state.range(0) / 10.0;
  const fs::path rec = MakeRecording();
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  RegisterLcmPlugins(&registry);
  Profile p;
  p.data.camchain = (rec / "camchain.yaml").string();
  p.data.imu = (rec / "imu.yaml").string();
  p.data.target = (rec / "target.yaml").string();
  p.ingest.estimate_every_s = 5;
  p.ingest.min_data_s = 5;
  IngestStatus last;
  for (auto _ : state) {
    lcm::LCM lcm("memq://");
    IngestSession session(p, registry, (kRoot / "out").string());
    std::atomic<bool> stop{false};
    long sent = 0;
    std::thread publisher([&] {
      PublishOptions o;
      o.speed = speed;
      const PublishStats s = PublishAslFolder(rec.string(), registry, o, [&](const std::string& ch, int64_t, const void* d, int n) {
        lcm.publish(ch, d, static_cast<unsigned>(n));
      });
      sent = s.imu + s.images;
      while (session.Status().logged_messages < sent) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      stop = true;
    });
    const IngestResult r = session.Run(&lcm, &stop, {});
    publisher.join();
    last = r.status;
  }
  const double images = static_cast<double>(last.images_detected + last.images_not_detected_live);
  state.counters["speed"] = speed;
  state.counters["images"] = images;
  state.counters["detected_live_share"] = images > 0 ? last.images_detected / images : 0;
  state.counters["images_per_s_needed"] = 40 * speed;
}
BENCHMARK(BM_IngestTwoCameras)->Arg(10)->Arg(15)->Arg(20)->Arg(30)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

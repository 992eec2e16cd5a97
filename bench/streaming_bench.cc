// Memory while streaming a long recording through detection (issue target: peak resident memory
// under 300 MB for 2,000 frames of 752x480, flat in the number of frames), for the asl folder and
// the rosbag source. The recording is built once in a temporary folder: 40 rendered AprilGrid
// views (EuRoC's cam0 model) listed cyclically in data.csv, a still IMU at 200 Hz, and the same as
// a ROS1 bag (mono8). Each run loads the whole recording with the data source as `vical calibrate`
// does; the peak resident set is reset before each run (/proc/self/clear_refs), so the counters are
// each run's own peak. Compare peak_rss_mib across frame counts in one run.
//   build/bench/vical_bench_streaming
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/io/asl_writer.h"
#include "core/io/kalibr_yaml.h"
#include "core/pipeline/controller.h"
#include "core/simulation/render.h"
#include "core/util/memory.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/register_builtins.h"
#include "plugins/targets/grid_targets.h"
#ifdef VICAL_HAVE_ROSBAG
#include "plugins/data_sources/rosbag/rosbag_data_source.h"
#endif

namespace {

using namespace vical;
namespace fs = std::filesystem;

const fs::path kRoot = fs::temp_directory_path() / "vical_bench_streaming";

// An ASL folder with `frames` images (40 distinct files, listed cyclically at 20 Hz).
fs::path MakeRecording(int frames) {
  const fs::path dir = kRoot / ("asl-" + std::to_string(frames));
  if (fs::exists(dir / "done")) return dir;
  fs::remove_all(dir);
  const fs::path images = kRoot / "images";
  PinholeCamera cam({458.654, 457.296, 367.215, 248.375}, "radtan", {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05},
                    752, 480);
  const AprilGridTarget grid(6, 6, 0.088, 0.3);
  if (!fs::exists(images / "39.png")) {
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
  }
  fs::create_directories(dir / "mav0" / "cam0");
  fs::create_directories(dir / "mav0" / "imu0");
  fs::create_symlink(images, dir / "mav0" / "cam0" / "data");
  const int64_t t0 = 1'000'000'000'000;
  {
    std::ofstream list(dir / "mav0" / "cam0" / "data.csv");
    list << "#timestamp [ns],filename\n";
    for (int i = 0; i < frames; ++i) list << t0 + i * 50'000'000LL << "," << (i % 40) << ".png\n";
    std::ofstream imu(dir / "mav0" / "imu0" / "data.csv");
    imu << "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";
    for (int i = 0; i < frames * 10 + 10; ++i) imu << t0 - 25'000'000 + i * 5'000'000LL << ",0,0,0,0,0,9.81\n";
  }
  KalibrCamera kc;
  kc.name = "cam0";
  kc.camera_model = "pinhole";
  kc.distortion_model = "radtan";
  kc.intrinsics = cam.intrinsics();
  kc.distortion_coeffs = cam.distortion();
  kc.width = 752;
  kc.height = 480;
  kc.rostopic = "/cam0/image_raw";
  WriteKalibrCamchain((dir / "camchain.yaml").string(), {kc});
  std::ofstream(dir / "imu.yaml") << "accelerometer_noise_density: 2.0e-3\naccelerometer_random_walk: 3.0e-3\n"
                                     "gyroscope_noise_density: 1.7e-4\ngyroscope_random_walk: 1.9e-5\nupdate_rate: 200.0\n"
                                     "rostopic: /imu0\n";
  KalibrTarget t;
  t.target_type = "aprilgrid";
  t.values = {{"tagRows", 6}, {"tagCols", 6}, {"tagSize", 0.088}, {"tagSpacing", 0.3}};
  WriteKalibrTarget((dir / "target.yaml").string(), t);
  std::ofstream(dir / "done") << "";
  return dir;
}

void Stream(benchmark::State& state, const std::string& source) {
  const int frames = static_cast<int>(state.range(0));
  const fs::path asl = MakeRecording(frames);
  fs::path data = asl;
#ifdef VICAL_HAVE_ROSBAG
  if (source == "rosbag") {
    data = asl / "recording.bag";  // the YAML files are beside it
    if (!fs::exists(data)) WriteAslAsRosbag(asl.string(), data.string(), {});
  }
#endif
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  Profile p;
  p.data.path = data.string();
  p.data.source = source;
  const double before = CurrentResidentMiB();
  const bool reset = ResetPeakResident();
  int with_target = 0;
  for (auto _ : state) {
    const Dataset d = LoadDataset(p, registry, {});
    with_target = d.cameras.at(0).detection->with_target;
  }
  state.counters["frames"] = frames;
  state.counters["frames_with_target"] = with_target;
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(frames) * state.iterations(), benchmark::Counter::kIsRate);
  state.counters["rss_before_mib"] = before;
  state.counters["peak_rss_mib"] = reset ? PeakResidentMiB() : -1;
}

void BM_StreamAslFolder(benchmark::State& state) { Stream(state, "asl"); }
BENCHMARK(BM_StreamAslFolder)->Arg(250)->Arg(500)->Arg(1000)->Arg(2000)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
#ifdef VICAL_HAVE_ROSBAG
void BM_StreamRosbag(benchmark::State& state) { Stream(state, "rosbag"); }
BENCHMARK(BM_StreamRosbag)->Arg(250)->Arg(2000)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
#endif

}  // namespace

BENCHMARK_MAIN();

// End to end on the 40 s checkerboard recording of issue 21 (profiles/scenarios/
// checkerboard-blur.yaml: 781 rendered 752x480 images with 3 ms of motion blur, 200 Hz IMU):
// loading, decoding, detection with tracking and calibration, timed as `vical calibrate` runs them.
// The reference, measured in the same run: session 4's detector (the sector detector with
// CALIB_CB_EXHAUSTIVE | CALIB_CB_ACCURACY on every image) on every 10th image on two threads,
// extrapolated to the whole recording, plus the same calibration time. The issue measured that
// pipeline at 472.6 s on the machine where Kalibr needed 191.1 s (ratio 2.47); Kalibr's time here
// is estimated as reference / 2.47, and `speedup_vs_kalibr` is that over ours (target: at least 5).
// A second reference of the machine's speed: the EuRoC calibration (../shared/data, corners given),
// which took 4.4 s on one machine of this project and 9.1 s on a slower one; Kalibr's 74.5 s is
// scaled by this machine's EuRoC time over 4.4 s (`kalibr_from_euroc_s`). Rendering the recording
// (about 35 s) is not timed.
//   build/bench/vical_bench_checkerboard
#include <benchmark/benchmark.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "plugins/register_builtins.h"

namespace {

using namespace vical;
using Clock = std::chrono::steady_clock;

const std::string& RecordingDir() {
  static const std::string dir = [] {
    const std::string d = (std::filesystem::temp_directory_path() / "vical_bench_checkerboard").string();
    std::filesystem::remove_all(d);
    PluginRegistry registry;
    RegisterBuiltinPlugins(&registry);
    const Scenario sc = LoadScenario(std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/checkerboard-blur.yaml");
    SimulationTruth truth;
    const Dataset data = Simulate(sc, registry, 0, &truth);
    WriteSimulation(sc, data, truth, d);
    return d;
  }();
  return dir;
}

void BM_CheckerboardRecordingEndToEnd(benchmark::State& state) {
  const std::string dir = RecordingDir();
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  Profile profile;
  profile.data.path = dir;
  LoadOptions load;
  load.output_dir = dir + "-out";
  load.redetect = true;
  double total = 0, detect = 0, fit = 0;
  int images = 0;
  bool valid = false;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    const Dataset d = LoadDataset(profile, registry, {}, load);
    const auto t1 = Clock::now();
    const CalibrationReport r = CalibrateDataset(d, profile, registry, {});
    const auto t2 = Clock::now();
    total = std::chrono::duration<double>(t2 - t0).count();
    fit = std::chrono::duration<double>(t2 - t1).count();
    detect = d.cameras.at(0).detection->wall_s;
    images = d.cameras.at(0).detection->images;
    valid = r.valid;
  }
  // The reference: session 4's detector on every 10th image, on two threads.
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/mav0/cam0/data")) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::atomic<size_t> next{0};
  const auto r0 = Clock::now();
  auto work = [&] {
    for (size_t i = next.fetch_add(10); i < files.size(); i = next.fetch_add(10)) {
      const cv::Mat grey = cv::imread(files[i], cv::IMREAD_GRAYSCALE);
      std::vector<cv::Point2f> corners;
      cv::findChessboardCornersSB(grey, cv::Size(7, 6), corners, cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
    }
  };
  std::thread other(work);
  work();
  other.join();
  const double sampled = std::chrono::duration<double>(Clock::now() - r0).count();
  const double reference = sampled * 10 + fit;
  state.counters["total_s"] = total;
  state.counters["detect_s"] = detect;
  state.counters["images_per_s"] = images / detect;
  state.counters["fit_s"] = fit;
  state.counters["session4_reference_s"] = reference;
  state.counters["speedup_vs_session4"] = reference / total;
  state.counters["kalibr_estimate_s"] = reference / (472.6 / 191.1);
  state.counters["speedup_vs_kalibr"] = reference / (472.6 / 191.1) / total;
  state.counters["valid"] = valid;
  const std::string euroc = std::string(VICAL_SOURCE_DIR) + "/../shared/data/euroc-imu-april";
  if (std::filesystem::exists(euroc)) {
    Profile p;
    p.data.path = euroc;
    const auto e0 = Clock::now();
    const Dataset d = LoadDataset(p, registry, {});
    CalibrateDataset(d, p, registry, {});
    const double euroc_s = std::chrono::duration<double>(Clock::now() - e0).count();
    state.counters["euroc_s"] = euroc_s;
    state.counters["kalibr_from_euroc_s"] = 74.5 * euroc_s / 4.4;
    state.counters["speedup_vs_kalibr_from_euroc"] = 74.5 * euroc_s / 4.4 / total;
  }
}

BENCHMARK(BM_CheckerboardRecordingEndToEnd)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();

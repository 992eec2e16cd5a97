// Joint calibration of a stereo rig against one of its cameras alone (issue 14: a stereo
// camera-IMU calibration of a 72 s recording at most 1.6 times a one-camera one): the simulated
// rig of profiles/scenarios/rig-stereo.yaml at 72 s, the whole calibration (initialisation, fit,
// frame rejection, noise levels, covariance) timed for [cam0] and for [cam0, cam1] in the same
// run, alternately, and the ratio of the sums reported.
//   build/bench/vical_bench_rig
#include <benchmark/benchmark.h>

#include <chrono>

#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "plugins/register_builtins.h"

namespace {

using namespace vical;

void BM_StereoAgainstOneCamera(benchmark::State& state) {
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  Scenario sc = LoadScenario(std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/rig-stereo.yaml");
  sc.duration_s = 72;
  const Dataset d = Simulate(sc, registry, 0, nullptr);
  Profile mono, stereo;
  stereo.data.cameras = {"cam0", "cam1"};
  double mono_s = 0, stereo_s = 0;
  auto time = [&](const Profile& p) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto fit = FitCalibration(d, p, registry, {});
    benchmark::DoNotOptimize(fit->report.T_cam_imu);
    if (!fit->report.covariance_ok) state.SkipWithError("no covariance");
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  for (auto _ : state) {
    mono_s += time(mono);
    stereo_s += time(stereo);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["one_camera_s"] = mono_s / n;
  state.counters["stereo_s"] = stereo_s / n;
  state.counters["ratio"] = stereo_s / mono_s;
}
BENCHMARK(BM_StereoAgainstOneCamera)->Unit(benchmark::kSecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();

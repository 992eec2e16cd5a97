// End-to-end calibration benchmark on the EuRoC imu_april sequence (../shared/data): load,
// initialise, optimise, covariance. Reports wall time, peak resident memory, LM iterations and
// time per iteration, and the time of each stage, for the basic, intrinsic and size-effect IMU
// models (all effects estimated). The three run one after the other in one process, so their
// time ratio is measured under the same machine load; the peak memory counter is the process's
// peak so far, so run one model alone for its own peak. BM_DiscoverEuRoC runs model discovery
// from the basic model (compare its time with BM_CalibrateEuRoC of the same run). BM_CalibrateEuRoCAssumedNoise
// is the basic calibration without estimating the noise levels (the default before issue 22):
//   build/bench/vical_bench_euroc [--benchmark_filter=SizeEffect]
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "core/pipeline/compare.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/discovery.h"
#include "core/util/memory.h"
#include "plugins/register_builtins.h"

namespace {

// The default profile on the EuRoC sequence; false (the benchmark marked skipped) without the data.
bool EurocProfile(benchmark::State& state, vical::Profile* profile) {
  const std::string path = std::string(VICAL_SHARED_DATA) + "/euroc-imu-april";
  if (!std::filesystem::exists(path)) {
    state.SkipWithError(("EuRoC data not found at " + path).c_str());
    return false;
  }
  profile->data.path = path;
  return true;
}

// One calibration of the sequence with the named IMU model (all its effects estimated); with
// `estimate_noise` false, the sigmas are the profile's and imu.yaml's (no re-weighting refits).
void CalibrateEuRoC(benchmark::State& state, const std::string& imu_model, bool estimate_noise = true) {
  vical::PluginRegistry registry;
  vical::RegisterBuiltinPlugins(&registry);
  vical::Profile base;
  if (!EurocProfile(state, &base)) return;
  base.estimation.estimate_noise = estimate_noise;
  const vical::Profile profile = vical::WithImuModel(base, imu_model, registry);
  vical::CalibrationReport report;
  double load_s = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const vical::Dataset d = vical::LoadDataset(profile, registry, {});
    load_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report = vical::CalibrateDataset(d, profile, registry, {});
  }
  state.counters["peak_rss_MiB"] = vical::PeakResidentMiB();
  state.counters["lm_iterations"] = report.solver.iterations;
  state.counters["s_per_lm_iteration"] = report.solver.wall_s / std::max(1, report.solver.iterations);
  state.counters["load_s"] = load_s;
  for (const auto& [stage, s] : report.stage_wall_s) state.counters[stage + "_s"] = s;
  state.counters["ceres_evaluator_s"] = report.solver.evaluator_s;
  state.counters["ceres_linear_solver_s"] = report.solver.linear_solver_s;
}
void BM_CalibrateEuRoC(benchmark::State& state) { CalibrateEuRoC(state, "basic"); }
void BM_CalibrateEuRoCAssumedNoise(benchmark::State& state) { CalibrateEuRoC(state, "basic", false); }
void BM_CalibrateEuRoCIntrinsic(benchmark::State& state) { CalibrateEuRoC(state, "intrinsic"); }
void BM_CalibrateEuRoCSizeEffect(benchmark::State& state) { CalibrateEuRoC(state, "size-effect"); }
// Model discovery from the basic model (issue target: at most 4 times one calibration).
void BM_DiscoverEuRoC(benchmark::State& state) {
  vical::PluginRegistry registry;
  vical::RegisterBuiltinPlugins(&registry);
  vical::Profile profile;
  if (!EurocProfile(state, &profile)) return;
  vical::DiscoveryResult r;
  for (auto _ : state) {
    const vical::Dataset d = vical::LoadDataset(profile, registry, {});
    r = vical::Discover(d, profile, registry, {}, {});
  }
  state.counters["causes"] = static_cast<double>(r.causes.size());
  state.counters["steps"] = static_cast<double>(r.steps.size());
  state.counters["peak_rss_MiB"] = vical::PeakResidentMiB();
}

// Interleaved repetitions so that a ratio of two models is measured under the same machine load.
BENCHMARK(BM_CalibrateEuRoC)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_CalibrateEuRoCAssumedNoise)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_CalibrateEuRoCIntrinsic)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_CalibrateEuRoCSizeEffect)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_DiscoverEuRoC)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

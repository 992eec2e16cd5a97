// End-to-end calibration benchmark on the EuRoC imu_april sequence (../shared/data): load,
// initialise, optimise, covariance. Reports wall time, peak resident memory, LM iterations and
// time per iteration, and the time of each stage, for the basic, intrinsic and size-effect IMU
// models (all effects estimated). The three run one after the other in one process, so their
// time ratio is measured under the same machine load; the peak memory counter is the process's
// peak so far, so run one model alone for its own peak. BM_DiscoverEuRoC runs model discovery
// from the basic model (compare its time with BM_CalibrateEuRoC of the same run). BM_CalibrateEuRoCAssumedNoise
// is the basic calibration without estimating the noise levels (the default before issue 22).
// BM_DiscoveryOverCalibrationEuRoC alternates a calibration and a discovery (their ratio: issue 16's
// target of at most 4). BM_SolverBackendsEuRoC alternates the normal-equations and the Ceres solver
// backends:
//   build/bench/vical_bench_euroc [--benchmark_filter=SizeEffect]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>
#include <filesystem>

#include "core/pipeline/compare.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/discovery.h"
#include "core/util/memory.h"
#include "core/diagnostics/statistics.h"
#include "plugins/register_builtins.h"

namespace {

using vical::Median;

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
  state.counters["solver_evaluator_s"] = report.solver.evaluator_s;
  state.counters["solver_linear_solver_s"] = report.solver.linear_solver_s;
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

// Discovery's target ratio measured alternately in one process: one calibration and one discovery
// of the same loaded dataset, three times each in turn (the ratio of their medians is the
// figure; the machine's load moves both alike).
void BM_DiscoveryOverCalibrationEuRoC(benchmark::State& state) {
  vical::PluginRegistry registry;
  vical::RegisterBuiltinPlugins(&registry);
  vical::Profile profile;
  if (!EurocProfile(state, &profile)) return;
  const vical::Dataset d = vical::LoadDataset(profile, registry, {});
  std::vector<double> t_calibrate, t_discover;
  auto seconds_of = [](auto&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  std::string causes;
  for (auto _ : state) {
    for (int k = 0; k < 3; ++k) {
      t_calibrate.push_back(seconds_of([&] { vical::CalibrateDataset(d, profile, registry, {}); }));
      t_discover.push_back(seconds_of([&] {
        const vical::DiscoveryResult r = vical::Discover(d, profile, registry, {}, {});
        causes.clear();
        for (const auto& c : r.causes) causes += (causes.empty() ? "" : ",") + c;
      }));
    }
  }
  state.counters["calibrate_s"] = Median(t_calibrate);
  state.counters["discover_s"] = Median(t_discover);
  state.counters["discover_over_calibrate"] = Median(t_discover) / Median(t_calibrate);
  state.SetLabel("causes: " + causes);
}

// The solver's two backends alternated in one process: vical's Levenberg-Marquardt on the normal
// equations (the default) and Ceres' (solver.backend: ceres, the path before it), EuRoC end to
// end with the default profile each time; counters: the median of each and their ratio.
void BM_SolverBackendsEuRoC(benchmark::State& state) {
  vical::PluginRegistry registry;
  vical::RegisterBuiltinPlugins(&registry);
  vical::Profile normal;
  if (!EurocProfile(state, &normal)) return;
  vical::Profile ceres = normal;
  ceres.solver.backend = vical::SolverBackend::kCeres;
  const vical::Dataset d = vical::LoadDataset(normal, registry, {});
  std::vector<double> t_normal, t_ceres;
  auto run = [&](const vical::Profile& p) {
    const auto t0 = std::chrono::steady_clock::now();
    vical::CalibrateDataset(d, p, registry, {});
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  for (auto _ : state) {
    for (int k = 0; k < 3; ++k) {
      t_normal.push_back(run(normal));
      t_ceres.push_back(run(ceres));
    }
  }
  state.counters["normal_equations_s"] = Median(t_normal);
  state.counters["ceres_s"] = Median(t_ceres);
  state.counters["ceres_over_normal_equations"] = Median(t_ceres) / Median(t_normal);
}

// Interleaved repetitions so that a ratio of two models is measured under the same machine load.
BENCHMARK(BM_CalibrateEuRoC)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_CalibrateEuRoCAssumedNoise)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_CalibrateEuRoCIntrinsic)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_CalibrateEuRoCSizeEffect)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_DiscoverEuRoC)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_DiscoveryOverCalibrationEuRoC)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();
BENCHMARK(BM_SolverBackendsEuRoC)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  vical::ReturnLargeBlocksToTheSystem();  // as the vical executable does
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

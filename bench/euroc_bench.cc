// End-to-end calibration benchmark on the EuRoC imu_april sequence (../shared/data): load,
// initialise, optimise, covariance. Reports wall time, peak resident memory, LM iterations and
// time per iteration, and the time of each stage. Run it alone (one calibration per process) so
// that the peak memory is this calibration's:
//   build/bench/vical_bench_euroc [--benchmark_filter=...]
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "core/pipeline/controller.h"
#include "core/util/memory.h"
#include "plugins/register_builtins.h"

namespace {

void BM_CalibrateEuRoC(benchmark::State& state) {
  const std::string path = std::string(VICAL_SHARED_DATA) + "/euroc-imu-april";
  if (!std::filesystem::exists(path)) {
    state.SkipWithError(("EuRoC data not found at " + path).c_str());
    return;
  }
  vical::PluginRegistry registry;
  vical::RegisterBuiltinPlugins(&registry);
  vical::Profile profile;
  profile.data.path = path;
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
BENCHMARK(BM_CalibrateEuRoC)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

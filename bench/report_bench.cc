// The report's cost on the EuRoC imu_april sequence (../shared/data): the plots computed from the
// fit (CalibrationPlots, part of every calibrate run) and report.html drawn from the folder's files
// (RenderHtmlReport, what `vical report` does), with the report's size. The fit is made once,
// outside the timed loops; BM_CalibrateOnce times that fit so that the report's share of a run is a
// ratio measured in the same process.
//   build/bench/vical_bench_report
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <memory>

#include "core/pipeline/controller.h"
#include "core/pipeline/fit_plots.h"
#include "core/pipeline/report_html.h"
#include "plugins/register_builtins.h"

namespace {

namespace fs = std::filesystem;

struct Fixture {
  vical::PluginRegistry registry;
  vical::Profile profile;
  std::unique_ptr<vical::Dataset> dataset;
  std::unique_ptr<vical::FittedCalibration> fit;
  fs::path out;
  double fit_s = 0;
};

// The EuRoC fit and its output folder, made at the first use; null without the data.
Fixture* EuRoC(benchmark::State& state) {
  static std::unique_ptr<Fixture> f;
  static bool tried = false;
  if (!tried) {
    tried = true;
    const std::string path = std::string(VICAL_SHARED_DATA) + "/euroc-imu-april";
    if (fs::exists(path)) {
      f = std::make_unique<Fixture>();
      vical::RegisterBuiltinPlugins(&f->registry);
      f->profile.data.path = path;
      f->dataset = std::make_unique<vical::Dataset>(vical::LoadDataset(f->profile, f->registry, {}));
      const auto t0 = std::chrono::steady_clock::now();
      f->fit = vical::FitCalibration(*f->dataset, f->profile, f->registry, {});
      f->fit_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      f->fit->report.plots = vical::CalibrationPlots(*f->dataset, *f->fit);
      f->out = fs::temp_directory_path() / "vical_bench_report";
      vical::WriteCalibrationOutputs(f->fit->report, f->out.string());
    }
  }
  if (!f) state.SkipWithError("EuRoC data not found under " VICAL_SHARED_DATA);
  return f.get();
}

void BM_CalibrationPlots(benchmark::State& state) {
  Fixture* f = EuRoC(state);
  if (!f) return;
  size_t plots = 0;
  for (auto _ : state) {
    const auto sections = vical::CalibrationPlots(*f->dataset, *f->fit);
    plots = 0;
    for (const auto& s : sections) plots += s.plots.size();
  }
  state.counters["plots"] = static_cast<double>(plots);
  state.counters["fit_s"] = f->fit_s;  // the calibration it belongs to, timed in this process
}

void BM_RenderHtmlReport(benchmark::State& state) {
  Fixture* f = EuRoC(state);
  if (!f) return;
  size_t bytes = 0;
  for (auto _ : state) bytes = vical::RenderHtmlReport(f->out.string()).size();
  state.counters["report_MB"] = bytes / 1e6;
  state.counters["fit_s"] = f->fit_s;
}

}  // namespace

BENCHMARK(BM_CalibrationPlots)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_RenderHtmlReport)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_MAIN();

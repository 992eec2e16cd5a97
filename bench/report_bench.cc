// The report's cost on the EuRoC imu_april sequence (../shared/data): the plots computed from the
// fit (CalibrationPlots, part of every calibrate run) and report.html drawn from the folder's files
// (RenderHtmlReport, what `vical report` does), with the report's size. The fit is made once,
// outside the timed loops; BM_CalibrateOnce times that fit so that the report's share of a run is a
// ratio measured in the same process.
//   build/bench/vical_bench_report
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include <nlohmann/json.hpp>

#include "core/pipeline/controller.h"
#include "core/pipeline/fit_plots.h"
#include "core/pipeline/plots_json.h"
#include "core/pipeline/report_html.h"
#include "core/util/atomic_file.h"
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

// plots.json written by vical's JsonWriter (WritePlotsJson: arrays on one line, 7 and 6
// significant digits) against the same document built and dumped with nlohmann-json (the numbers
// rounded to the same digits first, arrays as nlohmann writes them: one element per line with
// indentation 1, or no whitespace at all), to say with figures why the writer stays.
void BM_WritePlotsJson(benchmark::State& state) {
  Fixture* f = EuRoC(state);
  if (!f) return;
  const std::string path = (f->out / "bench-plots.json").string();
  for (auto _ : state) vical::WritePlotsJson(f->fit->report.plots, path);
  state.counters["file_MB"] = fs::file_size(path) / 1e6;
}

nlohmann::json PlotsAsNlohmann(const std::vector<vical::PlotSection>& sections) {
  auto rounded = [](const std::vector<double>& v, int digits) {
    nlohmann::json a = nlohmann::json::array();
    char buf[40];
    for (double x : v) {
      if (!std::isfinite(x)) {
        a.push_back(nullptr);
        continue;
      }
      std::snprintf(buf, sizeof buf, "%.*g", digits, x);
      a.push_back(std::strtod(buf, nullptr));
    }
    return a;
  };
  nlohmann::json doc = {{"format", "vical-plots"}, {"version", 1}, {"sections", nlohmann::json::array()}};
  for (const auto& s : sections) {
    nlohmann::json js = {{"title", s.title}, {"text", s.text}, {"plots", nlohmann::json::array()}};
    for (const auto& p : s.plots) {
      nlohmann::json jp = {{"name", p.name}, {"caption", p.caption}, {"title", p.options.title},
                           {"x_label", p.options.x_label}, {"y_label", p.options.y_label}, {"log_x", p.options.log_x},
                           {"log_y", p.options.log_y}, {"width", p.options.width}, {"height", p.options.height},
                           {"equal_aspect", p.options.equal_aspect}, {"symmetric_y", p.options.symmetric_y},
                           {"series", nlohmann::json::array()}};
      for (const auto& ps : p.series)
        jp["series"].push_back({{"label", ps.label}, {"color", ps.color}, {"dashed", ps.dashed},
                                {"x", rounded(ps.x, 7)}, {"y", rounded(ps.y, 6)}, {"y_hi", rounded(ps.y_hi, 6)}});
      if (p.heatmap) jp["heatmap"] = {{"cols", p.heatmap->cols}, {"rows", p.heatmap->rows}, {"values", rounded(p.heatmap->values, 6)}};
      js["plots"].push_back(std::move(jp));
    }
    doc["sections"].push_back(std::move(js));
  }
  return doc;
}

void BM_WritePlotsJsonNlohmann(benchmark::State& state) {
  Fixture* f = EuRoC(state);
  if (!f) return;
  const int indent = static_cast<int>(state.range(0));
  const std::string path = (f->out / "bench-plots-nlohmann.json").string();
  for (auto _ : state) vical::WriteFileAtomically(path, PlotsAsNlohmann(f->fit->report.plots).dump(indent) + "\n");
  state.counters["file_MB"] = fs::file_size(path) / 1e6;
}

}  // namespace

BENCHMARK(BM_WritePlotsJson)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_WritePlotsJsonNlohmann)->Arg(1)->Arg(-1)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_CalibrationPlots)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_RenderHtmlReport)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK_MAIN();

// The workbench's responsiveness (issue 12): while a three-model EuRoC comparison runs on the
// worker thread, the worst delay of the event loop (a 5 ms timer's lateness, with the run's
// progress and warnings arriving in the run panel); and opening the finished comparison (three fits,
// their plots, frame ledgers and the 3D scene): its wall time and this process's peak RSS.
// The comparison is made by the `vical` executable first, so that the peak RSS is the opening's.
//   QT_QPA_PLATFORM=offscreen build/ui/bench/vical_bench_gui
#include <benchmark/benchmark.h>

#include <QApplication>
#include <QElapsedTimer>
#include <QEventLoop>
#include <QTimer>
#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "plugins/all_plugins.h"
#include "ui/models/run_job.h"
#include "ui/widgets/comparison_panel.h"
#include "ui/widgets/main_window.h"
#include "ui/widgets/run_panel.h"

namespace {

namespace fs = std::filesystem;
const std::string kEuroc = VICAL_SHARED_DATA "/euroc-imu-april";
const std::string kProfile = VICAL_SOURCE_DIR "/profiles/euroc.yaml";

double PeakRssMib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return NAN;
}

// The finished comparison, made once by the vical executable (removed at the end).
std::string g_comparison;
std::string Comparison() {
  std::string& dir = g_comparison;
  if (!dir.empty()) return dir;
  dir = (fs::temp_directory_path() / ("vical-bench-gui-" + std::to_string(::getpid()))).string();
  const std::string cmd = std::string(VICAL_BINARY) + " compare --quiet --profile " + kProfile + " --out " + dir + " > /dev/null";
  if (std::system(cmd.c_str()) != 0) dir.clear();
  return dir;
}

void BM_OpenEurocComparison(benchmark::State& state) {
  if (!fs::exists(kEuroc)) return state.SkipWithError("../shared/data/euroc-imu-april is absent");
  const std::string dir = Comparison();
  if (dir.empty()) return state.SkipWithError("vical compare failed");
  vical::PluginRegistry registry;
  vical::RegisterAllPlugins(&registry);
  const double rss_before = PeakRssMib();
  double worst_s = 0;
  for (auto _ : state) {
    vical::ui::MainWindow w(&registry);
    w.resize(1400, 900);
    w.show();
    QElapsedTimer t;
    t.start();
    const bool ok = w.Open(QString::fromStdString(dir));
    QApplication::processEvents();  // lay out and paint what it opened
    const double s = t.nsecsElapsed() * 1e-9;
    if (!ok) return state.SkipWithError(w.ErrorText().toStdString().c_str());
    worst_s = std::max(worst_s, s);
    state.SetIterationTime(s);
    state.counters["fits"] = w.Comparison()->Fits()->rowCount();
  }
  state.counters["worst_open_s"] = worst_s;
  state.counters["peak_rss_mib"] = PeakRssMib();
  state.counters["peak_rss_before_mib"] = rss_before;
}
BENCHMARK(BM_OpenEurocComparison)->UseManualTime()->Iterations(3)->Unit(benchmark::kMillisecond);

void BM_EventLoopLatencyDuringEurocComparison(benchmark::State& state) {
  if (!fs::exists(kEuroc)) return state.SkipWithError("../shared/data/euroc-imu-april is absent");
  vical::PluginRegistry registry;
  vical::RegisterAllPlugins(&registry);
  for (auto _ : state) {
    vical::ui::MainWindow w(&registry);
    w.resize(1400, 900);
    w.show();
    const fs::path out = fs::temp_directory_path() / ("vical-bench-gui-run-" + std::to_string(::getpid()));
    fs::remove_all(out);
    w.Run()->SetProfile(QString::fromStdString(kProfile));
    w.Run()->SetOutput(QString::fromStdString(out.string()));
    std::vector<double> late_ms;
    QElapsedTimer clock;
    QTimer tick;
    const int period_ms = 5;
    tick.setTimerType(Qt::PreciseTimer);
    qint64 last = 0;
    QObject::connect(&tick, &QTimer::timeout, [&] {
      const qint64 now = clock.nsecsElapsed();
      if (last) late_ms.push_back(std::max(0.0, (now - last) * 1e-6 - period_ms));
      last = now;
    });
    QEventLoop loop;
    QObject::connect(w.Run(), &vical::ui::RunPanel::RunEnded, &loop, &QEventLoop::quit);
    clock.start();
    tick.start(period_ms);
    if (!w.Run()->Start(vical::ui::RunRequest::Kind::kCompare))
      return state.SkipWithError(w.Run()->ErrorText().toStdString().c_str());
    const auto t0 = std::chrono::steady_clock::now();
    loop.exec();
    const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    tick.stop();
    if (!w.Run()->ErrorText().isEmpty()) return state.SkipWithError(w.Run()->ErrorText().toStdString().c_str());
    std::sort(late_ms.begin(), late_ms.end());
    state.SetIterationTime(run_s);
    state.counters["ticks"] = static_cast<double>(late_ms.size());
    state.counters["worst_latency_ms"] = late_ms.empty() ? NAN : late_ms.back();
    state.counters["p99_latency_ms"] = late_ms.empty() ? NAN : late_ms[late_ms.size() * 99 / 100];
    state.counters["comparison_s"] = run_s;
    fs::remove_all(out);
  }
}
BENCHMARK(BM_EventLoopLatencyDuringEurocComparison)->UseManualTime()->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

int main(int argc, char** argv) {
  qputenv("QT_QPA_PLATFORM", qgetenv("QT_QPA_PLATFORM").isEmpty() ? "offscreen" : qgetenv("QT_QPA_PLATFORM"));
  QApplication app(argc, argv);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  if (!g_comparison.empty()) fs::remove_all(g_comparison);
  return 0;
}

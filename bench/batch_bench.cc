// `vical batch` throughput: 8 simulated recordings (the 2013 paper's scenario, 20 s each), each
// calibration on one thread (solver.num_threads: 1), run with --jobs 1 and --jobs 2 alternately in
// one process; the counter `speedup` is the ratio of their median wall times (this machine: 2 cores).
//   build/bench/vical_bench_batch
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

double RunSeconds(const std::string& command) {
  const auto t0 = std::chrono::steady_clock::now();
  if (std::system(command.c_str()) != 0) return -1;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void BM_BatchJobs2OverJobs1(benchmark::State& state) {
  const fs::path dir = fs::temp_directory_path() / "vical_bench_batch";
  const std::string vical = VICAL_BINARY;
  fs::create_directories(dir);
  std::ofstream(dir / "one-thread.yaml") << "schema_version: 1\nsolver:\n  num_threads: 1\n";
  std::ofstream manifest(dir / "fleet.yaml");
  manifest << "schema_version: 1\nrun: calibrate\nprofile: one-thread.yaml\ndatasets:\n";
  for (int k = 0; k < 8; ++k) {
    const fs::path d = dir / ("rig-" + std::to_string(k));
    if (!fs::exists(d / "truth.json") &&
        RunSeconds(vical + " simulate --scenario " + VICAL_SOURCE_DIR + "/profiles/scenarios/paper-2013.yaml --duration 20 --trial " +
                   std::to_string(k) + " --out " + d.string() + " > /dev/null") < 0) {
      state.SkipWithError("vical simulate failed");
      return;
    }
    manifest << "  - " << d.filename().string() << "\n";
  }
  manifest.close();
  std::vector<double> t1, t2;
  for (auto _ : state) {
    for (int rep = 0; rep < 2; ++rep) {
      for (int jobs : {1, 2}) {
        const double t = RunSeconds(vical + " batch --quiet --manifest " + (dir / "fleet.yaml").string() + " --out " +
                                    (dir / ("out-" + std::to_string(jobs))).string() + " --jobs " + std::to_string(jobs));
        if (t < 0) {
          state.SkipWithError("vical batch failed");
          return;
        }
        (jobs == 1 ? t1 : t2).push_back(t);
      }
    }
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  state.counters["jobs1_s"] = median(t1);
  state.counters["jobs2_s"] = median(t2);
  state.counters["speedup"] = median(t1) / median(t2);
}
BENCHMARK(BM_BatchJobs2OverJobs1)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();

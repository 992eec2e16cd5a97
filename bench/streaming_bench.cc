// Memory while streaming a long recording through detection (issue target: peak resident memory
// under 300 MB for 2,000 frames of 752x480, flat in the number of frames), for the asl folder and
// the rosbag source. The recording is built once in a temporary folder: 40 rendered AprilGrid
// views (EuRoC's cam0 model) listed cyclically in data.csv, a still IMU at 200 Hz, and the same as
// a ROS1 bag (mono8). Each run loads the whole recording with the data source as `vical calibrate`
// does; the peak resident set is reset before each run (/proc/self/clear_refs), so the counters are
// each run's own peak. Compare peak_rss_mib across frame counts in one run.
//   build/bench/vical_bench_streaming
#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>

#include "bench/rendered_rig.h"
#include "core/pipeline/controller.h"
#include "core/util/memory.h"
#include "plugins/register_builtins.h"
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
  bench::WriteRenderedViews(kRoot / "images");
  bench::WriteRig(dir, kRoot / "images", 1, frames, 200.0);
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

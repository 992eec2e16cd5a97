// Live ingest headroom (issue target: keep up with two 752x480 cameras at 20 Hz and a 400 Hz IMU
// with detection running). A 20 s recording (40 rendered AprilGrid views cycled on cam0 and cam1,
// a 400 Hz IMU) is published over memq:// at `speed` times real time into an IngestSession that
// logs every message, detects in its workers and makes live estimates every 5 s. Counters: the
// share of images detected live (1: it kept up; the log always holds every image), the images
// detected per second of the whole run (the queue's drain included) and the headroom over the
// 40 images/s of two cameras at 20 Hz (see the counter's comment).
//   build/bench/vical_bench_ingest
#include <benchmark/benchmark.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "bench/rendered_rig.h"
#include "plugins/lcm/ingest.h"
#include "plugins/lcm/publish.h"
#include "plugins/lcm/register_lcm.h"
#include "plugins/register_builtins.h"

namespace {

using namespace vical;
namespace fs = std::filesystem;

const fs::path kRoot = fs::temp_directory_path() / "vical_bench_ingest";

fs::path MakeRecording() {
  const fs::path dir = kRoot / "asl";
  if (fs::exists(dir / "done")) return dir;
  fs::remove_all(dir);
  bench::WriteRenderedViews(kRoot / "images");
  bench::WriteRig(dir, kRoot / "images", 2, 400, 400.0);
  std::ofstream(dir / "done") << "";
  return dir;
}

void BM_IngestTwoCameras(benchmark::State& state) {
  const double speed = state.range(0) / 10.0;
  const fs::path rec = MakeRecording();
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  RegisterLcmPlugins(&registry);
  Profile p;
  p.data.camchain = (rec / "camchain.yaml").string();
  p.data.imu = (rec / "imu.yaml").string();
  p.data.target = (rec / "target.yaml").string();
  p.ingest.estimate_every_s = 5;
  p.ingest.min_data_s = 5;
  IngestStatus last;
  double wall_s = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    lcm::LCM lcm("memq://");
    IngestSession session(p, registry, (kRoot / "out").string());
    std::atomic<bool> stop{false};
    long sent = 0;
    std::thread publisher([&] {
      PublishOptions o;
      o.speed = speed;
      const PublishStats s = PublishAslFolder(rec.string(), registry, o, [&](const std::string& ch, int64_t, const void* d, int n) {
        lcm.publish(ch, d, static_cast<unsigned>(n));
      });
      sent = s.imu + s.images;
      while (session.Status().logged_messages < sent) std::this_thread::sleep_for(std::chrono::milliseconds(10));
      stop = true;
    });
    const IngestResult r = session.Run(&lcm, &stop, {});
    publisher.join();
    last = r.status;
    wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const double images = static_cast<double>(last.images_detected + last.images_not_detected_live);
  state.counters["speed"] = speed;
  state.counters["images"] = images;
  state.counters["detected_live_share"] = images > 0 ? last.images_detected / images : 0;
  state.counters["images_per_s_needed"] = 40 * speed;
  // Sustained: images detected per second of the whole run, the drain of the queue included.
  state.counters["detected_per_s"] = wall_s > 0 ? last.images_detected / wall_s : 0;
  // Headroom: where detection saturated (not every image detected live), the detected rate over the
  // 40 images/s needed; where it kept up, the speed itself (a lower bound).
  const double share = images > 0 ? last.images_detected / images : 0;
  state.counters["headroom"] = share < 1 ? (wall_s > 0 ? last.images_detected / wall_s / 40 : 0) : speed;
}
BENCHMARK(BM_IngestTwoCameras)->Arg(10)->Arg(15)->Arg(20)->Arg(30)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

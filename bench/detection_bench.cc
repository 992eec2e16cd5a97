// Target detection throughput on 752x480 frames (issue target: at least 60 frames/s on the 2-core
// machine). Frames are rendered (EuRoC's cam0 model, the 6x6 AprilGrid or a 9x6 checkerboard
// 0.7 m away, slight blur and noise), so the benchmark needs no data; with ../shared/data present,
// the real EuRoC frame euroc_0.png is measured too. Threads(2) detects on both cores at once.
//   build/bench/vical_bench_detection
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "core/simulation/render.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/detectors/aprilgrid_detector.h"
#include "plugins/detectors/checkerboard_detector.h"
#include "plugins/detectors/grey_image.h"

namespace {

using namespace vical;

RenderedImage Frame(const Target& target) {
  PinholeCamera cam({458.654, 457.296, 367.215, 248.375}, "radtan", {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05},
                    752, 480);
  RenderOptions o;
  o.blur_sigma_px = 0.7;
  o.noise_sigma = 2.0;
  return RenderTarget(cam, target,
                      TargetFacingCamera(target, Eigen::Vector3d(0, 0, 0.7), 0.35 * Eigen::Vector3d(1, 0.6, 0.1).normalized()),
                      o);
}

const std::shared_ptr<const AprilGridTarget> kGrid = std::make_shared<AprilGridTarget>(6, 6, 0.088, 0.3);
const std::shared_ptr<const CheckerboardTarget> kBoard = std::make_shared<CheckerboardTarget>(6, 9, 0.04, 0.04);

void Run(benchmark::State& state, const TargetDetector& det, const ImageView& view) {
  size_t corners = 0;
  for (auto _ : state) corners = det.Detect(view).ids.size();
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["corners"] = static_cast<double>(corners);
}

void BM_AprilGridRendered(benchmark::State& state) {
  static const RenderedImage img = Frame(*kGrid);
  static const AprilGridDetector det(kGrid);
  Run(state, det, img.view());
}

// The real EuRoC frame, or empty (with the benchmark marked skipped) without ../shared/data.
const cv::Mat* EurocFrame(benchmark::State& state) {
  static const cv::Mat img = [] {
    const std::string path = std::string(VICAL_SHARED_DATA) + "/images/aprilgrid/euroc_0.png";
    return std::filesystem::exists(path) ? cv::imread(path, cv::IMREAD_GRAYSCALE) : cv::Mat();
  }();
  if (img.empty()) {
    state.SkipWithError("euroc_0.png not found under ../shared/data/images");
    return nullptr;
  }
  return &img;
}

void BM_AprilGridEuroc(benchmark::State& state) {
  static const AprilGridDetector det(kGrid);
  if (const cv::Mat* img = EurocFrame(state)) Run(state, det, ViewOf(*img));
}

// The same frames with session 2's detector: the shrunk pass over the whole image at full
// resolution (search_board_region = false, shrunk_quad_decimate = 1). The ratio to the runs above
// is what the board region and the decimated shrunk pass save.
AprilGridDetectorOptions FullSearch() {
  AprilGridDetectorOptions o;
  o.search_board_region = false;
  o.shrunk_quad_decimate = 1.0;
  return o;
}

void BM_AprilGridRenderedFullSearch(benchmark::State& state) {
  static const RenderedImage img = Frame(*kGrid);
  static const AprilGridDetector det(kGrid, FullSearch());
  Run(state, det, img.view());
}

void BM_AprilGridEurocFullSearch(benchmark::State& state) {
  static const AprilGridDetector det(kGrid, FullSearch());
  if (const cv::Mat* img = EurocFrame(state)) Run(state, det, ViewOf(*img));
}

void BM_CheckerboardRendered(benchmark::State& state) {
  static const RenderedImage img = Frame(*kBoard);
  static const CheckerboardDetector det(kBoard);
  Run(state, det, img.view());
}

BENCHMARK(BM_AprilGridRendered)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_AprilGridEuroc)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_AprilGridRenderedFullSearch)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_AprilGridEurocFullSearch)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_CheckerboardRendered)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);

}  // namespace

BENCHMARK_MAIN();

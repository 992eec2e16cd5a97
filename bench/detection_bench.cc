// Target detection throughput on 752x480 frames (issue target: at least 60 frames/s on the 2-core
// machine). Frames are rendered (EuRoC's cam0 model, the 6x6 AprilGrid or a 9x6 checkerboard
// 0.7 m away, slight blur and noise), so the benchmark needs no data; with ../shared/data present,
// the real EuRoC frame euroc_0.png is measured too. Threads(2) detects on both cores at once.
// Checkerboards (issue 21: at least 60 images/s on two threads): a rendered 752x480 video of a 6x7
// board moving with 3 ms of motion blur, followed by the tracker as the image stream does (full
// detection where the track is lost and every 10th frame); every frame detected in full for
// comparison; the real frames of ../shared/data/images/checkerboard (640x480 and 1280x960) in full;
// and session 4's detector (the sector detector with CALIB_CB_EXHAUSTIVE | CALIB_CB_ACCURACY) on
// the same video, the reference the issue measured.
//   build/bench/vical_bench_detection
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <opencv2/calib3d.hpp>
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

// The rendered checkerboard video: 80 frames (4 s at 20 Hz) of a 6x7 board 0.9 m away sweeping
// across the image and turning, 3 ms of motion blur over the exposure, defocus, uneven light, noise.
const std::vector<RenderedImage>& CheckerboardVideo() {
  static const std::vector<RenderedImage> video = [] {
    PinholeCamera cam({458.654, 457.296, 367.215, 248.375}, "radtan", {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05},
                      752, 480);
    const CheckerboardTarget board(6, 7, 0.07, 0.07);
    const PixelRays rays = ComputePixelRays(cam);
    auto pose_at = [&](double t) {
      return TargetFacingCamera(board, Eigen::Vector3d(0.15 * std::sin(1.1 * t), 0.08 * std::sin(1.7 * t), 0.9),
                                Eigen::Vector3d(0.3 * std::sin(1.3 * t), 0.25 * std::cos(0.9 * t), 0.5 * std::sin(0.7 * t)));
    };
    RenderOptions o;
    o.supersampling = 2;
    o.blur_sigma_px = 0.7;
    o.noise_sigma = 2.0;
    o.light_gradient_x = 0.3;
    std::vector<RenderedImage> v;
    for (int k = 0; k < 80; ++k) {
      std::vector<Pose> exposure;
      for (int j = 0; j < 4; ++j) exposure.push_back(pose_at(0.05 * k + 0.003 * ((j + 0.5) / 4 - 0.5)));
      o.seed = 7 + k;
      v.push_back(RenderTargetDuringExposure(rays, board, exposure, o));
    }
    return v;
  }();
  return video;
}
const std::shared_ptr<const CheckerboardTarget> kBoard67 = std::make_shared<CheckerboardTarget>(6, 7, 0.07, 0.07);

void BM_CheckerboardVideoTracked(benchmark::State& state) {
  const auto& video = CheckerboardVideo();
  static const CheckerboardDetector det(kBoard67);
  auto tracker = det.CreateTracker();
  size_t k = 0, accepted = 0, tracked = 0, frames = 0;
  int64_t t_ns = 0;
  for (auto _ : state) {
    if (k == video.size()) k = 0, tracker = det.CreateTracker();  // a new recording
    const TargetDetection d = tracker->Next(video[k++].view(), t_ns += 50'000'000);
    accepted += d.accepted, tracked += d.tracked, ++frames;
  }
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["accepted"] = double(accepted) / frames;
  state.counters["tracked"] = double(tracked) / frames;
}

void BM_CheckerboardVideoFull(benchmark::State& state) {
  const auto& video = CheckerboardVideo();
  static const CheckerboardDetector det(kBoard67);
  size_t k = 0, accepted = 0, frames = 0;
  for (auto _ : state) {
    accepted += det.Detect(video[k++ % video.size()].view()).accepted;
    ++frames;
  }
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["accepted"] = double(accepted) / frames;
}

// Session 4's detector on the same video: the reference of the issue.
void BM_CheckerboardVideoSession4Reference(benchmark::State& state) {
  const auto& video = CheckerboardVideo();
  size_t k = 0, found = 0, frames = 0;
  for (auto _ : state) {
    const RenderedImage& img = video[(k++ * 7) % video.size()];
    const cv::Mat grey(img.height, img.width, CV_8UC1, const_cast<uint8_t*>(img.pixels.data()));
    std::vector<cv::Point2f> corners;
    found += cv::findChessboardCornersSB(grey, cv::Size(7, 6), corners, cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
    ++frames;
  }
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["accepted"] = double(found) / frames;
}

void BM_CheckerboardReal(benchmark::State& state) {
  static const std::vector<std::pair<cv::Mat, std::shared_ptr<const CheckerboardTarget>>> frames = [] {
    std::vector<std::pair<cv::Mat, std::shared_ptr<const CheckerboardTarget>>> f;
    const std::string dir = std::string(VICAL_SHARED_DATA) + "/images/checkerboard";
    if (!std::filesystem::exists(dir)) return f;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      const bool kalibr = name.rfind("kalibr_9x8", 0) == 0;
      f.emplace_back(cv::imread(e.path().string(), cv::IMREAD_GRAYSCALE),
                     std::make_shared<CheckerboardTarget>(kalibr ? 8 : 6, 9, 0.02, 0.02));
    }
    return f;
  }();
  if (frames.empty()) {
    state.SkipWithError("../shared/data/images/checkerboard not found");
    return;
  }
  std::vector<CheckerboardDetector> dets;
  for (const auto& f : frames) dets.emplace_back(f.second);
  size_t k = 0, accepted = 0, n = 0;
  for (auto _ : state) {
    const size_t i = k++ % frames.size();
    accepted += dets[i].Detect(ViewOf(frames[i].first)).accepted;
    ++n;
  }
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["accepted"] = double(accepted) / n;
}

BENCHMARK(BM_CheckerboardVideoTracked)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_CheckerboardVideoFull)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_CheckerboardVideoSession4Reference)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_CheckerboardReal)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_AprilGridRendered)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_AprilGridEuroc)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_AprilGridRenderedFullSearch)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_AprilGridEurocFullSearch)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);
BENCHMARK(BM_CheckerboardRendered)->Unit(benchmark::kMillisecond)->UseRealTime()->Threads(1)->Threads(2);

}  // namespace

BENCHMARK_MAIN();

// Camera calibration (`vical calibrate-cameras`) at the size: 2 cameras x 1,500 frames of
// a hardware-triggered stereo rig (tests/support/stereo_views.h: pinhole-radtan, EuRoC-like lenses,
// 0.3 px noise), from uncalibrated cameras to the covariance; the frames' corner count as a
// counter. And the real EuRoC cam_april sequence (2 x 30 frames) where ../shared/data has it.
//   build/bench/vical_bench_camera_calibration
#include <benchmark/benchmark.h>

#include <filesystem>

#include "core/geometry/so3.h"
#include "core/pipeline/camera_calibration.h"
#include "core/pipeline/controller.h"
#include "plugins/register_builtins.h"
#include "tests/support/stereo_views.h"

namespace {

using namespace vical;

void BM_CalibrateCamerasStereo(benchmark::State& state) {
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  KalibrTarget t;
  t.target_type = "aprilgrid";
  t.values = {{"tagRows", 6}, {"tagCols", 6}, {"tagSize", 0.088}, {"tagSpacing", 0.3}};
  const TargetPtr target = registry.CreateTarget(t);
  auto model = [&](std::vector<double> f, std::vector<double> k) {
    KalibrCamera c;
    c.camera_model = "pinhole";
    c.distortion_model = "radtan";
    c.intrinsics = std::move(f);
    c.distortion_coeffs = std::move(k);
    c.width = 752;
    c.height = 480;
    return registry.CreateCameraModel(c);
  };
  const auto cam0 = model({458, 457, 367, 248}, {-0.28, 0.074, 2e-4, 2e-5});
  const auto cam1 = model({457, 456, 380, 255}, {-0.283, 0.075, -1e-4, -4e-5});
  const auto start = model({}, {});
  testing::StereoViewsOptions o;
  o.views = static_cast<int>(state.range(0));
  const Pose T_c1_c0(ExpSO3<double>(Eigen::Vector3d(0.01, -0.02, 0.005)), Eigen::Vector3d(-0.11, 0.002, -0.001));
  const Dataset d = testing::StereoViews({cam0, cam1}, {Pose(), T_c1_c0}, {start, start}, target, o);
  long corners = 0;
  for (const auto& c : d.cameras)
    for (const auto& f : c.frames) corners += static_cast<long>(f.corners.size());
  for (auto _ : state) {
    const CameraCalibrationResult r = CalibrateCameras(d, {});
    benchmark::DoNotOptimize(r.cameras.data());
    if (!r.covariance_ok) state.SkipWithError("no covariance");
  }
  state.counters["frames"] = 2.0 * o.views;
  state.counters["corners"] = static_cast<double>(corners);
}
BENCHMARK(BM_CalibrateCamerasStereo)->Arg(1500)->Arg(300)->Unit(benchmark::kSecond)->Iterations(1);

void BM_CalibrateCamerasEurocCamApril(benchmark::State& state) {
  const std::string path = std::string(VICAL_SHARED_DATA) + "/euroc-cam-april";
  if (!std::filesystem::exists(path + "/mav0/cam0/corners.csv")) {
    state.SkipWithError("../shared/data/euroc-cam-april not found");
    return;
  }
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  Profile p;
  p.data.path = path;
  LoadOptions lo;
  lo.cameras_only = true;
  const Dataset d = LoadDataset(p, registry, {}, lo);
  for (auto _ : state) benchmark::DoNotOptimize(CalibrateCameras(d, {}).cameras.data());
}
BENCHMARK(BM_CalibrateCamerasEurocCamApril)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();

// The direct camera error's cost per image (issue 13): one frame's DirectFrameError evaluated with
// and without its Jacobians, and the QR-reduced SplineFactor around it, for the pixels a 752x480
// view of the 2013 paper's AprilGrid gives at the gradient threshold, at the paper's N = 5 poses over
// the exposure and a J x J PSF. Prints per-frame milliseconds and, from them, the seconds a 10 s
// chunk (200 frames) would spend in this error over 10 Levenberg-Marquardt iterations (one
// evaluation with Jacobians each) on one core: the part of the 60 s budget the frame error
// takes before any solver work.
//   build/bench/vical_bench_direct
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <vector>

#include "core/estimator/spline_factor.h"
#include "core/simulation/render.h"
#include "plugins/camera_errors/direct/direct_frame_error.h"
#include "plugins/camera_errors/direct/formation_render.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/targets/grid_targets.h"

namespace {

using namespace vical;
using namespace vical::direct;

struct Frame {
  std::shared_ptr<TargetTexture> texture;
  std::shared_ptr<RayTable> rays;
  std::vector<PixelSample> pixels;
  Pose view;
};

// The pixels of a rendered view whose grey-level gradient exceeds 20 levels/px (eq. 24's tau),
// thinned to the capture's budget.
Frame MakeFrame(const FormationOptions& o) {
  static const AprilGridTarget grid(6, 6, 0.088, 0.3);
  Frame f;
  f.texture = std::make_shared<TargetTexture>(grid);
  const PinholeCamera camera({460, 460, 376, 240}, "radtan", {-0.28, 0.07, 0.0002, 0.00002}, 752, 480);
  f.rays = std::make_shared<RayTable>(camera);
  f.view = TargetFacingCamera(grid, {0.02, -0.01, 0.8}, {0.25, -0.2, 0.1}).Inverse();
  const auto image = RenderFormation(*f.rays, *f.texture, {f.view}, FormationParameters(), FormationOptions());
  for (int v = 1; v < 479; ++v)
    for (int u = 1; u < 751; ++u) {
      const size_t i = static_cast<size_t>(v) * 752 + u;
      const double gx = 0.5 * (image[i + 1] - image[i - 1]), gy = 0.5 * (image[i + 752] - image[i - 752]);
      if (gx * gx + gy * gy < 400) continue;
      PixelSample px;
      px.u = static_cast<uint16_t>(u), px.v = static_cast<uint16_t>(v);
      px.measured = image[i];
      if (!FootprintHalfWidths(*f.rays, f.view, o.psf_step_px, &px)) continue;
      f.pixels.push_back(px);
    }
  // The capture's budget (PixelCaptureOptions::max_pixels, 8000): the same diagonal lattice.
  const size_t k = (f.pixels.size() + 7999) / 8000;
  std::vector<PixelSample> kept;
  for (const PixelSample& px : f.pixels)
    if ((static_cast<int>(px.u) + 3 * static_cast<int>(px.v)) % k == 0) kept.push_back(px);
  f.pixels.swap(kept);
  return f;
}

// The blocks at the view (T_target_imu = view, T_cam_imu = identity), poses 1 mrad apart.
std::vector<std::vector<double>> Parameters(const FormationOptions& o, const Pose& view) {
  std::vector<std::vector<double>> p;
  for (int n = 0; n < o.blur_poses; ++n) p.push_back({0.001 * n, 0, 0, view.t.x(), view.t.y(), view.t.z()});
  p.push_back({0, 0, 0, 1});
  p.push_back({0, 0, 0});
  p.push_back({200, 0, 0, 0, 0, 0});
  p.push_back({0.1});
  p.push_back({10});
  p.push_back(std::vector<double>(o.psf_weights(), 1.0));
  p.push_back({0, 0});
  p.push_back({1});  // a linear response
  return p;
}

void BM_DirectFrameError(benchmark::State& state) {
  FormationOptions o;
  o.psf_size = static_cast<int>(state.range(0));
  o.blur_poses = static_cast<int>(state.range(1));
  const bool jacobians = state.range(2) != 0;
  const Frame f = MakeFrame(o);
  const DirectFrameError cost(f.pixels, f.rays, o, f.texture, f.view.R, 2.0);
  auto params = Parameters(o, f.view);
  std::vector<const double*> ptr;
  for (auto& b : params) ptr.push_back(b.data());
  std::vector<double> r(f.pixels.size());
  std::vector<std::vector<double>> J;
  std::vector<double*> jptr;
  for (auto& b : params) {
    J.emplace_back(f.pixels.size() * b.size());
    jptr.push_back(J.back().data());
  }
  const auto start = std::chrono::steady_clock::now();
  if (!cost.Evaluate(ptr.data(), r.data(), nullptr)) {
    state.SkipWithError("the frame does not evaluate at the view");
    return;
  }
  for (auto _ : state) {
    const bool ok = cost.Evaluate(ptr.data(), r.data(), jacobians ? jptr.data() : nullptr);
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(r.data());
  }
  const double per_frame_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / std::max<int64_t>(1, state.iterations());
  state.counters["pixels"] = static_cast<double>(f.pixels.size());
  state.counters["samples_per_pixel"] = o.psf_weights() * o.blur_poses;
  state.counters["bytes_per_frame"] = static_cast<double>(f.pixels.size() * sizeof(PixelSample));
  state.counters["ray_table_bytes"] = static_cast<double>(f.rays->bytes());  // once per camera
  // 200 frames x 10 evaluations, one core: seconds of the 10 s chunk's budget.
  state.counters["chunk_s_per_10_iterations"] = 2000 * per_frame_s;
}
BENCHMARK(BM_DirectFrameError)
    ->ArgNames({"J", "N", "jacobians"})
    ->Args({5, 5, 1})
    ->Args({5, 5, 0})
    ->Args({3, 5, 1})
    ->Args({5, 1, 1})
    ->Unit(benchmark::kMillisecond);

// The frame as the solver sees it: the SplineFactor with N terms over the exposure, its rows
// reduced by QR (the reduction's own cost on top of the frame error's).
void BM_DirectFrameFactorReduced(benchmark::State& state) {
  FormationOptions o;
  const Frame f = MakeFrame(o);
  UniformBSpline pose(4, 6, 0, 10'000'000, 40);
  for (int i = 0; i < pose.num_knots(); ++i) {
    double* c = pose.knot(i);
    c[0] = c[1] = c[2] = 0;
    c[3] = f.view.t.x(), c[4] = f.view.t.y(), c[5] = f.view.t.z();
  }
  auto params = Parameters(o, f.view);
  std::vector<std::vector<double>> fixed(params.begin() + o.blur_poses, params.end());
  double d = 0, te = 0.003;
  SplineFactorSpec spec;
  for (int n = 0; n < o.blur_poses; ++n) {
    SplineTerm t{&pose, 150'000'000, {0}, true};
    t.exposure_fraction = ExposureFraction(n, o.blur_poses);
    spec.terms.push_back(t);
  }
  for (auto& b : fixed) spec.static_blocks.push_back({b.data(), static_cast<int>(b.size())});
  spec.time_offset = &d;
  spec.offset_padding_s = 0.02;
  spec.exposure_time = &te;
  spec.exposure_max_s = 0.02;
  spec.inner.reset(new DirectFrameError(f.pixels, f.rays, o, f.texture, f.view.R, 2.0));
  auto factor = SplineFactor::Create(std::move(spec));
  std::vector<std::vector<double>> J;
  std::vector<double*> jptr;
  for (int s : factor->parameter_block_sizes()) {
    J.emplace_back(static_cast<size_t>(factor->num_residuals()) * s);
    jptr.push_back(J.back().data());
  }
  std::vector<double> r(factor->num_residuals());
  const auto start = std::chrono::steady_clock::now();
  for (auto _ : state) {
    const bool ok = factor->Evaluate(factor->blocks().data(), r.data(), jptr.data());
    benchmark::DoNotOptimize(ok);
  }
  const double per_frame_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / std::max<int64_t>(1, state.iterations());
  state.counters["pixels"] = static_cast<double>(f.pixels.size());
  state.counters["rows_after_qr"] = factor->num_residuals();
  state.counters["chunk_s_per_10_iterations"] = 2000 * per_frame_s;
}
BENCHMARK(BM_DirectFrameFactorReduced)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

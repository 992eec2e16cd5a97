// The direct camera error's whole calibration against the corner calibration of the same chunk
// (issue 13: a 10 s chunk, 200 frames at 752x480, in under 60 s on this 2-core machine; the ratio
// to the corners measured in the same run; peak memory under 1 GB for 60 s of images at 20 Hz).
// The recording: checkerboard-blur.yaml's camera and motion (3 ms of motion blur, 0.7 px of
// defocus, vignetting, 2 levels of noise; its camera-fixed light gradient left out) with two rests
// of 1.2 s for the PSF, rendered by core/simulation/render.h and written as a folder of PNG images.
// Each calibration reads the folder (detection, and for the direct error the pixels it keeps) and
// runs the whole of FitCalibration: initialisation, fit, frame rejection, noise levels, covariance;
// the direct one includes its corner start. Reported: seconds of each (loading apart), their
// ratio, the direct error's pixels per frame, and the peak resident memory of the direct run.
//   build/bench/vical_bench_direct_calibration [--duration S] [--max-pixels N]
// The defaults are the 10 s chunk and direct.max_pixels 2000; --duration 60 gives the
// memory figure for a minute of images.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "core/util/memory.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"

using namespace vical;

int main(int argc, char** argv) {
  double duration_s = 10;
  int max_pixels = 2000;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--duration")) duration_s = std::atof(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--max-pixels")) max_pixels = std::atoi(argv[i + 1]);
    else {
      std::fprintf(stderr, "usage: %s [--duration S] [--max-pixels N]\n", argv[0]);
      return 2;
    }
  }
  ReturnLargeBlocksToTheSystem();
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  Scenario sc = LoadScenario(std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/checkerboard-blur.yaml");
  sc.duration_s = duration_s;
  sc.render_light_gradient.setZero();
  sc.trajectory.rests = {{1.5, 1.2}, {std::min(5.0, duration_s - 2.5), 1.2}};
  testing::TempDir dir;
  {
    SimulationTruth truth;
    const Dataset d = Simulate(sc, registry, 0, &truth);
    WriteSimulation(sc, d, truth, dir.path().string());
  }
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); };

  Profile corner;
  corner.data.path = dir.path().string();
  Profile direct = corner;
  direct.model.camera_error = "direct";
  direct.model.imu_effects = {"exposure-time", "vignetting"};
  direct.estimation.camera.direct.psf_step_px = 0.75;
  direct.estimation.camera.direct.capture.max_pixels = max_pixels;

  double corner_fit_s = 0, corner_load_s = 0;
  {
    const auto t0 = Clock::now();
    const Dataset d = LoadDataset(corner, registry, {});
    corner_load_s = seconds(t0);
    const auto t1 = Clock::now();
    const auto fit = FitCalibration(d, corner, registry, {});
    corner_fit_s = seconds(t1);
    std::printf("corner: %d frames, load %.2f s, calibration %.2f s, converged %d\n", fit->report.frames_used,
                corner_load_s, corner_fit_s, fit->report.solver.converged);
  }
  ResetPeakResident();
  const double rss_before = CurrentResidentMiB();
  const auto t0 = Clock::now();
  const Dataset d = LoadDataset(direct, registry, {});
  const double direct_load_s = seconds(t0);
  size_t pixels = 0, frames = 0;
  for (const CameraFrame& f : d.cameras.at(0).frames)
    if (!f.pixels.empty()) pixels += f.pixels.size(), ++frames;
  const auto t1 = Clock::now();
  const auto fit = FitCalibration(d, direct, registry, {});
  const double direct_fit_s = seconds(t1);
  const CalibrationReport& r = fit->report;
  const double start_s = r.start_fit ? r.start_fit->wall_s : 0;
  std::printf("direct: %d frames (%zu with pixels, %zu pixels each on average, %.1f KiB per frame), load %.2f s, "
              "calibration %.2f s (of which the corner start %.2f s), converged %d\n",
              r.frames_used, frames, frames ? pixels / frames : 0, frames ? pixels * 12.0 / frames / 1024 : 0.0,
              direct_load_s, direct_fit_s, start_s, r.solver.converged);
  std::printf("ratio direct / corner calibration: %.2f (the direct refinement alone: %.2f)\n", direct_fit_s / corner_fit_s,
              (direct_fit_s - start_s) / corner_fit_s);
  std::printf("peak resident memory of the direct run: %.0f MiB (%.0f MiB before it)\n", PeakResidentMiB(), rss_before);
  for (const auto& [stage, s] : r.stage_wall_s) std::printf("  stage %-14s %.2f s\n", stage.c_str(), s);
  return 0;
}

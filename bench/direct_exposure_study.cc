// The exposure time from the motion blur, the 2017 paper's protocol (issue 13): recordings at
// 1, 2 and 3 ms of exposure, each cut into 10 chunks of 10 s, each chunk calibrated with the direct
// error (effects exposure-time and vignetting, the PSF from the chunk's rest). Per exposure: the
// mean estimate and its error, the spread of the ten estimates and the mean sigma they reported
// (consistent sigmas: spread ~ sigma), and the extrinsics' and time offset's errors of the direct
// and the corner calibration of the same chunks (the corner one is the direct error's start).
// The images come from core/simulation/render.h (checkerboard-blur.yaml's camera and motion, its
// camera-fixed light gradient left out), not from the direct error's own image formation.
// --joint-psf adds the effect psf: the kernel estimated with every frame, not held at the rest's
// estimate.
//   build/bench/vical_bench_direct_exposure [--chunks N] [--exposures-ms 1,2,3] [--joint-psf]
//                                           [--psf-size J] [--psf-step-px MU]   (default 5, 0.75)
//                                           [--renderer direct] [--supersampling N] [--max-iterations N]
// --renderer direct renders with the direct error's own image formation instead of render.h;
// --supersampling N: N x N samples per pixel and N^2 instants over the exposure (the scenario: 3).
// --max-iterations N: the solver's limit (the profile's default: 50).
// --blur-poses N: the direct error's poses over the exposure (the profile's default: 5).
// --imu-noise-scale S: the IMU's noise densities and random walks times S (0.1: a tactical-grade
//   IMU, whose extrinsics the camera error limits rather than the IMU).
// --cluster-ms W: the window of the second clustered sigma computed here (default 50: a frame period).
// --only-chunk K: calibrate chunk K alone (the recording still has all chunks, so the same images).
// --verbose: every solver iteration's cost and every stage on stderr.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "core/geometry/so3.h"
#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "core/solver/fixed_information.h"
#include "core/util/memory.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"

using namespace vical;

namespace {

struct Stats {
  std::vector<double> v;
  double mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? NAN : s / v.size();
  }
  double stddev() const {
    if (v.size() < 2) return NAN;
    const double m = mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / (v.size() - 1));
  }
  double rms() const {
    double s = 0;
    for (double x : v) s += x * x;
    return v.empty() ? NAN : std::sqrt(s / v.size());
  }
};

}  // namespace

int main(int argc, char** argv) {
  int chunks = 10;
  std::vector<double> exposures_ms = {1, 2, 3};
  bool joint_psf = false;
  int psf_size = 5;
  double psf_step_px = 0.75;
  std::string renderer;  // empty: render.h
  int supersampling = 0;  // 0: the scenario's
  int max_iterations = 0;  // 0: the profile's
  int only_chunk = -1;
  int blur_poses = 0;  // 0: the profile's
  double cluster_ms = 50;
  double imu_noise_scale = 1;
  bool verbose = false;
  for (int i = 1; i < argc; i += 2) {
    if (!std::strcmp(argv[i], "--joint-psf")) {
      joint_psf = true;
      --i;
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
      --i;
    } else if (i + 1 >= argc) {
      std::fprintf(stderr, "%s: %s needs a value\n", argv[0], argv[i]);
      return 2;
    } else if (!std::strcmp(argv[i], "--renderer")) {
      renderer = argv[i + 1];
    } else if (!std::strcmp(argv[i], "--max-iterations")) {
      max_iterations = std::atoi(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--blur-poses")) {
      blur_poses = std::atoi(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--imu-noise-scale")) {
      imu_noise_scale = std::atof(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--cluster-ms")) {
      cluster_ms = std::atof(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--only-chunk")) {
      only_chunk = std::atoi(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--supersampling")) {
      supersampling = std::atoi(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--psf-size")) {
      psf_size = std::atoi(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--psf-step-px")) {
      psf_step_px = std::atof(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--chunks")) {
      chunks = std::atoi(argv[i + 1]);
    } else if (!std::strcmp(argv[i], "--exposures-ms")) {
      exposures_ms.clear();
      std::stringstream ss(argv[i + 1]);
      for (std::string x; std::getline(ss, x, ',');) exposures_ms.push_back(std::atof(x.c_str()));
    } else {
      std::fprintf(stderr, "usage: %s [--chunks N] [--exposures-ms 1,2,3] [--joint-psf] [--psf-size J] [--psf-step-px MU] [--renderer direct] [--supersampling N] [--max-iterations N] [--blur-poses N] [--imu-noise-scale S] [--cluster-ms W] [--only-chunk K] [--verbose]\n", argv[0]);
      return 2;
    }
  }
  ReturnLargeBlocksToTheSystem();
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  std::printf("exposure | chunks | mean estimate | error of the mean | spread | mean sigma (clustered) | "
              "translation error RMS direct / corner [mm] | rotation [deg] | time offset [ms]\n");
  for (double exposure_ms : exposures_ms) {
    Scenario sc = LoadScenario(std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/checkerboard-blur.yaml");
    sc.duration_s = 10.0 * chunks + 1;
    sc.exposure_s = exposure_ms * 1e-3;
    sc.render_light_gradient.setZero();
    sc.noise.accelerometer_noise_density *= imu_noise_scale;
    sc.noise.accelerometer_random_walk *= imu_noise_scale;
    sc.noise.gyroscope_noise_density *= imu_noise_scale;
    sc.noise.gyroscope_random_walk *= imu_noise_scale;
    sc.renderer = renderer;
    if (supersampling > 0) sc.render_supersampling = supersampling;
    sc.trajectory.rests.clear();
    for (int k = 0; k < chunks; ++k) sc.trajectory.rests.push_back({10.0 * k + 4.0, 1.2});  // one per chunk
    testing::TempDir dir;
    SimulationTruth truth;
    {
      const Dataset d = Simulate(sc, registry, 0, &truth);
      WriteSimulation(sc, d, truth, dir.path().string(), &registry);
    }
    // The sigmas' counterparts of the errors: |sigma| of the translation and rotation (the RMS of
    // |error| estimates it), the time offset's sigma.
    Stats st_direct, st_corner, sr_direct, sr_corner, sd_direct, sd_corner;
    Stats te, sigma, sigma_frame, sigma_view, offset_sigma_view, dt_direct, dt_corner, dr_direct, dr_corner, dd_direct, dd_corner;
    RunCallbacks cb;
    if (verbose) {
      cb.iteration = [](const IterationEvent& e) {
        std::fprintf(stderr, "  %s iteration %d: cost %.6e\n", e.solver.c_str(), e.iteration, e.cost);
      };
      cb.warn = [](const std::string& w) { std::fprintf(stderr, "  warning: %s\n", w.c_str()); };
    }
    for (int k = 0; k < chunks; ++k) {
      if (only_chunk >= 0 && k != only_chunk) continue;
      Profile p;
      p.data.path = dir.path().string();
      p.data.time_window = {10.0 * k, 10.0 * (k + 1)};
      p.model.camera_error = "direct";
      p.model.imu_effects = {"exposure-time", "vignetting"};
      if (joint_psf) p.model.imu_effects.push_back("psf");
      p.estimation.camera.direct.psf_size = psf_size;
      p.estimation.camera.direct.psf_step_px = psf_step_px;
      p.estimation.camera.direct.capture.max_pixels = 2000;
      if (max_iterations > 0) p.solver.max_iterations = max_iterations;
      if (blur_poses > 0) p.estimation.camera.direct.blur_poses = blur_poses;
      try {
        const Dataset d = LoadDataset(p, registry, {});
        const auto fit = FitCalibration(d, p, registry, cb);
        const CalibrationReport& r = fit->report;
        for (const ParameterEstimate& e : r.parameters)
          if (e.name == "exposure_time") te.v.push_back(e.value[0] * 1e3), sigma.v.push_back(e.sigma[0] * 1e3);
        dt_direct.v.push_back((r.T_cam_imu.t - truth.T_cam_imu.t).norm() * 1e3);
        dr_direct.v.push_back(RotationAngle((truth.T_cam_imu.Inverse() * r.T_cam_imu).R) * 180 / M_PI);
        dd_direct.v.push_back((r.timeshift_cam_imu_s - truth.timeshift_cam_imu_s) * 1e3);
        st_direct.v.push_back(r.sigma_translation_m.norm() * 1e3);
        sr_direct.v.push_back(r.sigma_rotation_rad.norm() * 180 / M_PI);
        sd_direct.v.push_back(r.sigma_timeshift_s * 1e3);
        if (r.start_fit) {
          st_corner.v.push_back(r.start_fit->sigma_translation_m.norm() * 1e3);
          sr_corner.v.push_back(r.start_fit->sigma_rotation_rad.norm() * 180 / M_PI);
          sd_corner.v.push_back(r.start_fit->sigma_timeshift_s * 1e3);
          dt_corner.v.push_back((r.start_fit->T_cam_imu.t - truth.T_cam_imu.t).norm() * 1e3);
          dr_corner.v.push_back(RotationAngle((truth.T_cam_imu.Inverse() * r.start_fit->T_cam_imu).R) * 180 / M_PI);
          dd_corner.v.push_back((r.start_fit->timeshift_cam_imu_s - truth.timeshift_cam_imu_s) * 1e3);
        }
        // The clustered (sandwich) sigmas: of 0.25 s (five neighbouring views) from the report
        // (direct.clustered_sigma_window_s, results.json's sigma_clustered), and of one frame
        // period (the frame and the IMU samples around it) computed here.
        // The fit keeps its last factorisation (at its estimate) where it estimated the noise levels.
        const EstimatorGraph& graph = fit->problem->graph();
        const CovarianceResult cov = fit->covariance.factor ? fit->covariance : ComputeCovariance(graph, /*keep_factor=*/true);
        // Of the exposure [ms], the translation (sqrt of the trace) [mm], the time offset [us]: the
        // model's, 50 ms, 250 ms.
        double exposure_sigma[3] = {sigma.v.empty() ? NAN : sigma.v.back(), NAN, NAN};
        double translation_sigma[3] = {r.sigma_translation_m.norm() * 1e3, NAN, NAN};
        double offset_sigma[3] = {r.sigma_timeshift_s * 1e6, NAN, NAN};
        for (const ParameterEstimate& e : r.parameters) {
          if (e.sigma_clustered.size() == 0) continue;
          if (e.name == "exposure_time") exposure_sigma[2] = e.sigma_clustered[0] * 1e3;
          if (e.name == "T_cam_imu.translation") translation_sigma[2] = e.sigma_clustered.norm() * 1e3;
          if (e.name == "timeshift_cam_imu") offset_sigma[2] = e.sigma_clustered[0] * 1e6;
        }
        const auto te_at = cov.offsets.find("exposure_time"), t_at = cov.offsets.find("T_cam_imu.translation"),
                   d_at = cov.offsets.find("timeshift_cam_imu");
        if (cov.ok && cov.factor && te_at != cov.offsets.end() && t_at != cov.offsets.end() && d_at != cov.offsets.end()) {
          const auto t0 = std::chrono::steady_clock::now();
          const ClusteredCovarianceResult cc = ClusteredCovariance(graph, *cov.factor, std::llround(cluster_ms * 1e6), 2);
          const Eigen::MatrixXd& C = cc.joint;
          std::fprintf(stderr, "  clustered covariance, %d clusters of %.0f ms, %d calibration coordinates: %.2f s (250 ms, in the fit: %.2f s)\n",
                       cc.clusters, cluster_ms, static_cast<int>(C.rows()),
                       std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
                       r.stage_wall_s.count("clustered covariance") ? r.stage_wall_s.at("clustered covariance") : NAN);
          exposure_sigma[1] = std::sqrt(C(te_at->second, te_at->second)) * 1e3;
          translation_sigma[1] = std::sqrt(C.block(t_at->second, t_at->second, 3, 3).trace()) * 1e3;
          offset_sigma[1] = std::sqrt(C(d_at->second, d_at->second)) * 1e6;
        }
        sigma_frame.v.push_back(exposure_sigma[1]);
        sigma_view.v.push_back(exposure_sigma[2]);
        offset_sigma_view.v.push_back(offset_sigma[2]);
        std::fprintf(stderr,
                     "%.0f ms chunk %d: t_e %.4f ms (sigma %.4f, clustered %.0f ms %.4f, 250 ms %.4f), |dt| %.3f mm direct, "
                     "%.3f mm corner (translation sigma %.3f, clustered %.3f, %.3f mm), time offset error %+.2f us "
                     "direct, %+.2f us corner (sigma %.2f, clustered %.2f, %.2f us), %s\n",
                     exposure_ms, k, te.v.back(), exposure_sigma[0], cluster_ms, exposure_sigma[1], exposure_sigma[2], dt_direct.v.back(),
                     dt_corner.v.empty() ? NAN : dt_corner.v.back(), translation_sigma[0], translation_sigma[1],
                     translation_sigma[2], dd_direct.v.back() * 1e3, dd_corner.v.empty() ? NAN : dd_corner.v.back() * 1e3,
                     offset_sigma[0], offset_sigma[1], offset_sigma[2], r.solver.converged ? "converged" : "NOT converged");
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%.0f ms chunk %d failed: %s\n", exposure_ms, k, e.what());
      }
    }
    std::printf("%.1f ms | %zu | %.4f ms | %+.4f ms | %.4f ms | %.4f ms (clustered %.0f ms %.4f, 250 ms %.4f) | %.3f / %.3f | "
                "%.4f / %.4f | %.4f / %.4f\n",
                exposure_ms, te.v.size(), te.mean(), te.mean() - exposure_ms, te.stddev(), sigma.mean(), cluster_ms,
                sigma_frame.mean(), sigma_view.mean(), dt_direct.rms(),
                dt_corner.rms(), dr_direct.rms(), dr_corner.rms(), dd_direct.rms(), dd_corner.rms());
    std::printf("  sigmas (RMS) | | | | | | %.3f / %.3f | %.4f / %.4f | %.4f / %.4f (direct clustered 250 ms %.4f)\n",
                st_direct.rms(), st_corner.rms(), sr_direct.rms(), sr_corner.rms(), sd_direct.rms(), sd_corner.rms(),
                offset_sigma_view.rms() * 1e-3);
    std::fflush(stdout);
  }
  return 0;
}

// The direct camera error as a profile selects it (issue 13): `model.camera_error: direct`
// calibrates from the images' grey levels, starting from the corner calibration. The images come
// from core/simulation/render.h (point samples of Target::Reflectance, a Gaussian defocus, motion
// blur as instants over the exposure): an independent renderer, not the direct error's own image
// formation.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>

#include "core/geometry/so3.h"
#include "core/io/asl_writer.h"
#include "core/estimator/spline_factor.h"
#include "core/pipeline/compare.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/discovery.h"
#include "core/pipeline/discovery_report.h"
#include "core/pipeline/fit_plots.h"
#include "core/pipeline/report.h"
#include "core/pipeline/run_files.h"
#include "core/simulation/simulator.h"
#include "plugins/camera_errors/direct/direct_camera_error.h"
#include "plugins/camera_errors/direct/direct_frame_error.h"
#include "plugins/camera_errors/direct/formation_render.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

const std::string kProfiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";

class DirectCalibrationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    RegisterBuiltinPlugins(&registry_);
    // checkerboard-blur.yaml's camera and motion, 8 s with two rests of 1.2 s (the PSF's static
    // frames, two views): 3 ms of motion blur, 0.7 px of defocus, vignetting and 2 levels of
    // noise. Its light falling off across the image (fixed to the camera, not to the target) is
    // left out: eq. 19's light lives on the target, and this test is about the geometry and the
    // blur. The same recording again with 0.1 % hot pixels stuck at 200 levels (same seeds: only
    // they differ; below the saturation level, so the pixel capture keeps those it selects).
    scenario_ = LoadScenario(kProfiles + "scenarios/checkerboard-blur.yaml");
    scenario_.duration_s = 8;
    scenario_.render_light_gradient.setZero();
    scenario_.trajectory.rests = {{1.5, 1.2}, {5.0, 1.2}};
    static testing::TempDir dir, hot;
    dir_ = &dir;
    hot_dir_ = &hot;
    const Dataset d = Simulate(scenario_, registry_, 0, &truth_);
    WriteSimulation(scenario_, d, truth_, dir.path().string());
    hot_scenario_ = scenario_;
    hot_scenario_.render_hot_pixels = 0.001;
    hot_scenario_.render_hot_level = 200;
    WriteSimulation(hot_scenario_, d, truth_, hot.path().string());
  }

  static Profile DirectProfile() {
    Profile p;
    p.data.path = dir_->path().string();
    p.model.camera_error = "direct";
    p.model.imu_effects = {"exposure-time", "vignetting"};
    DirectErrorOptions& d = p.estimation.camera.direct;
    d.psf_size = 5;
    d.psf_step_px = 0.75;  // the kernel reaches +-1.9 px: 0.7 px of defocus on a pixel's box
    d.capture.max_pixels = 1500;
    return p;
  }

  // Calibrates `profile`, checking what every direct fit must have.
  static std::unique_ptr<FittedCalibration> Fit(const Profile& p, std::vector<std::string>* warnings) {
    RunCallbacks cb;
    cb.warn = [warnings](const std::string& w) { warnings->push_back(w); };
    const Dataset d = LoadDataset(p, registry_, cb);
    size_t pixels = 0, frames = 0;
    for (const CameraFrame& f : d.cameras.at(0).frames)
      if (!f.pixels.empty()) pixels += f.pixels.size(), ++frames;
    EXPECT_GT(frames, 80u) << "the data source was to keep the pixels of the frames with the target";
    auto fit = FitCalibration(d, p, registry_, cb);
    const CalibrationReport& r = fit->report;
    EXPECT_TRUE(r.solver.converged) << r.solver.message;
    EXPECT_EQ(r.camera_error, "direct");
    EXPECT_TRUE(r.start_fit && r.start_fit->camera_error == "corner") << "the direct error starts from the corners";
    EXPECT_TRUE(r.residuals.count("direct"));
    EXPECT_TRUE(r.noise_levels_used);
    return fit;
  }

  // The extrinsics and the time offset of `r` within 4 of its sigmas of the truth.
  static void ExpectWithinFourSigma(const CalibrationReport& r, const SimulationTruth& truth) {
    const Eigen::Vector3d dt = r.T_cam_imu.t - truth.T_cam_imu.t;
    const Eigen::Vector3d drot = LogSO3(Eigen::Matrix3d(r.T_cam_imu.R * truth.T_cam_imu.R.transpose()));  // as the sigmas: left, camera axes
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(std::abs(dt[i]), 4 * r.sigma_translation_m[i])
          << "translation " << i << ": " << dt[i] * 1e3 << " mm, sigma " << r.sigma_translation_m[i] * 1e3;
      EXPECT_LE(std::abs(drot[i]), 4 * r.sigma_rotation_rad[i]) << "rotation " << i;
    }
    const double dshift = r.timeshift_cam_imu_s - truth.timeshift_cam_imu_s;
    EXPECT_LE(std::abs(dshift), 4 * r.sigma_timeshift_s) << dshift * 1e3 << " ms";
  }

  // Simulates and writes `sc` into `dir`; DirectProfile() for it.
  static Profile Recorded(const Scenario& sc, const testing::TempDir& dir, SimulationTruth* truth) {
    const Dataset sim = Simulate(sc, registry_, 0, truth);
    WriteSimulation(sc, sim, *truth, dir.path().string(), &registry_);
    Profile p = DirectProfile();
    p.data.path = dir.path().string();
    return p;
  }

  static PluginRegistry registry_;
  static Scenario scenario_, hot_scenario_;
  static SimulationTruth truth_;
  static testing::TempDir* dir_;
  static testing::TempDir* hot_dir_;
};
PluginRegistry DirectCalibrationTest::registry_;
Scenario DirectCalibrationTest::scenario_;
Scenario DirectCalibrationTest::hot_scenario_;
SimulationTruth DirectCalibrationTest::truth_;
testing::TempDir* DirectCalibrationTest::dir_ = nullptr;
testing::TempDir* DirectCalibrationTest::hot_dir_ = nullptr;

// The extrinsics and the time offset within 4 of the estimator's sigmas (with the noise levels
// estimated from the fit: render.h's point samples are not the box-filtered texture, which shows
// as grey-level residuals of about 1.5 times the noise on the edges), the PSF from the rests'
// frames. The exposure time within 5 % of the truth: its sigma (microseconds) is that of
// independent pixels, but render.h's errors (3 x 3 point samples per pixel, each at one of 9
// instants) are alike along an edge; measured 3.019 ms for 3 ms on a 12 s recording.
TEST_F(DirectCalibrationTest, FromRenderedBlurredImagesWithinItsSigmas) {
  std::vector<std::string> warnings;
  auto fit = Fit(DirectProfile(), &warnings);
  const CalibrationReport& r = fit->report;
  for (const auto& w : warnings) EXPECT_EQ(w.find("no static frames"), std::string::npos) << w;
  ExpectWithinFourSigma(r, truth_);
  const Eigen::Vector3d dt = r.T_cam_imu.t - truth_.T_cam_imu.t;
  double exposure = NAN;
  for (const ParameterEstimate& e : r.parameters)
    if (e.name == "exposure_time") exposure = e.value[0];
  RecordProperty("exposure_ms", std::to_string(exposure * 1e3));
  RecordProperty("translation_error_mm", std::to_string(dt.norm() * 1e3));
  const Eigen::Vector3d dt_corner = r.start_fit->T_cam_imu.t - truth_.T_cam_imu.t;
  RecordProperty("corner_translation_error_mm", std::to_string(dt_corner.norm() * 1e3));
  RecordProperty("direct_noise_levels", std::to_string(r.residuals.at("direct").rms));
  EXPECT_NEAR(exposure, scenario_.exposure_s, 0.05 * scenario_.exposure_s);
  // render.h's images are not the error's formation (point samples, a Gaussian defocus): the misfit
  // (3.2 levels RMS against 2 of noise) is alike along edges and over neighbouring frames. The
  // clustered sigma of the exposure, which only the images determine, must show it: above the
  // model's by more than 4 standard errors of a sigma from K clusters (0.5 sqrt(2 / K) each;
  // measured 2.6 times the model's at K = 29). The translation, which the IMU limits (its noise
  // as simulated), stays the model's within the same 4 standard errors (measured 0.86 to 0.92).
  ASSERT_GE(r.clustered.clusters, 16);
  RecordProperty("clusters", std::to_string(r.clustered.clusters));
  const double four_se = 4 * 0.5 * std::sqrt(2.0 / r.clustered.clusters);
  int checked = 0;
  for (const ParameterEstimate& e : r.parameters) {
    if (e.name != "exposure_time" && e.name != "T_cam_imu.translation") continue;
    ASSERT_EQ(e.sigma_clustered.size(), e.sigma.size()) << e.name;
    for (int i = 0; i < e.sigma.size(); ++i, ++checked) {
      const double ratio = e.sigma_clustered[i] / e.sigma[i];
      RecordProperty("clustered_ratio_" + e.name + "_" + std::to_string(i), std::to_string(ratio));
      if (e.name == "exposure_time")
        EXPECT_GT(ratio, 1 + four_se) << "the clustered sigma does not see the formation's misfit";
      else
        EXPECT_NEAR(ratio, 1.0, four_se) << e.name << " " << i;
    }
  }
  EXPECT_EQ(checked, 4);
}

// Hot pixels (the criterion): 0.1 % of the sensor's pixels stuck at 200 levels in every
// image move the extrinsics by less than their sigma (the Huber loss bounds each pixel's pull; at
// 255 the saturation threshold would leave them out before any loss). Then the report's
// findings: the pixels listed as outlying are the hot ones, and the figures of three frames.
TEST_F(DirectCalibrationTest, HotPixelsMoveTheExtrinsicsByLessThanTheirSigma) {
  std::vector<std::string> warnings;
  auto clean = Fit(DirectProfile(), &warnings);
  Profile p = DirectProfile();
  p.data.path = hot_dir_->path().string();
  auto hot = Fit(p, &warnings);
  const CalibrationReport &a = clean->report, &b = hot->report;
  const Eigen::Vector3d dt = b.T_cam_imu.t - a.T_cam_imu.t;
  const Eigen::Vector3d drot = LogSO3(Eigen::Matrix3d(b.T_cam_imu.R * a.T_cam_imu.R.transpose()));
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(dt[i]), a.sigma_translation_m[i]) << "translation " << i << ": " << dt[i] * 1e3 << " mm";
    EXPECT_LT(std::abs(drot[i]), a.sigma_rotation_rad[i]) << "rotation " << i;
  }
  RecordProperty("hot_translation_change_mm", std::to_string(dt.norm() * 1e3));
  RecordProperty("hot_rotation_change_deg", std::to_string(drot.norm() * 180 / M_PI));

  const Dataset d = LoadDataset(p, registry_, {});
  const auto findings = CameraErrorFindingsOf(d, *hot);
  ASSERT_EQ(findings.size(), 1u);
  const CameraErrorFindings& f = findings[0].findings;
  const CameraModel& model = *d.cameras.at(0).model;
  const std::vector<size_t> truth = HotPixels(hot_scenario_, 0, model.width(), model.height());
  const std::set<size_t> hot_set(truth.begin(), truth.end());
  size_t listed_hot = 0;
  for (const OutlyingPixel& o : f.outlying_pixels) listed_hot += hot_set.count(static_cast<size_t>(o.v) * model.width() + o.u);
  // Of the hot pixels, those the error used in at least kMinUses frames (the others it cannot tell
  // from noise): how many of them were listed.
  std::map<size_t, int> uses;
  for (const Factor& factor : hot->problem->graph().factors()) {
    const auto* sf = dynamic_cast<const SplineFactor*>(factor.cost.get());
    const auto* fe = sf ? dynamic_cast<const direct::DirectFrameError*>(&sf->inner()) : nullptr;
    if (!fe) continue;
    for (const direct::PixelSample& px : fe->pixels())
      if (hot_set.count(static_cast<size_t>(px.v) * model.width() + px.u)) ++uses[static_cast<size_t>(px.v) * model.width() + px.u];
  }
  int findable = 0;
  for (const auto& [pixel, n] : uses) findable += n >= DirectCameraError::kMinUses ? 1 : 0;
  RecordProperty("hot_pixels", static_cast<int>(truth.size()));
  RecordProperty("hot_pixels_findable", findable);
  RecordProperty("outlying_listed", static_cast<int>(f.outlying_pixels.size()));
  RecordProperty("outlying_listed_hot", static_cast<int>(listed_hot));
  ASSERT_GT(findable, 20) << "the recording was to show hot pixels to the error";
  EXPECT_GE(listed_hot, 0.9 * findable) << "hot pixels found";
  EXPECT_GE(listed_hot, 0.9 * f.outlying_pixels.size()) << "listed pixels that are not hot";
  // Three frames' panels (image | rendering | difference), in results.json and report.html.
  ASSERT_EQ(f.figures.size(), static_cast<size_t>(DirectCameraError::kFigureFrames));
  for (const CameraErrorFigure& fig : f.figures) {
    EXPECT_EQ(fig.grey.size(), static_cast<size_t>(fig.width) * fig.height);
    EXPECT_GT(fig.width, 3 * 100) << "three panels of the board";
  }
  CalibrationReport report = hot->report;
  report.camera_findings = findings;
  testing::TempDir out;
  WriteCalibrationOutputs(report, out.path().string());
  std::ifstream in(out.path() / "results.json");
  const std::string results((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(results.find("\"camera_error_findings\""), std::string::npos);
  for (const CameraErrorFigure& fig : f.figures)
    EXPECT_TRUE(std::filesystem::exists(out.path() / "figures" / ("cam0-" + fig.name + ".png"))) << fig.name;
  std::ifstream html_in(out.path() / "report.html");
  const std::string html((std::istreambuf_iterator<char>(html_in)), std::istreambuf_iterator<char>());
  size_t images = 0;
  for (size_t at = html.find("data:image/png;base64,"); at != std::string::npos; at = html.find("data:image/png;base64,", at + 1)) ++images;
  EXPECT_EQ(images, f.figures.size());
  EXPECT_NE(html.find("Outlying pixels"), std::string::npos);
}

// The direct error on images of its own image formation (the simulator's renderer "direct": the
// box-filtered print, a 7 x 7 kernel at 0.5 px for the 0.7 px defocus, 4 poses over the exposure,
// then the same noise). Given the rendering's kernel, with the estimator's kernel size, spacing and
// poses the same, the model is exact: the exposure time, extrinsics and time offset must lie within
// 4 of its sigmas, the exposure within the 0.02 ms. Then the same recording with the kernel
// estimated from the rests' frames: the kernel against the rendering's (both max 1: the largest
// difference of a weight, and the ratio of their RMS radii), and what its error does to t_e.
TEST_F(DirectCalibrationTest, OnItsOwnImageFormationEveryQuantityWithinFourSigma) {
  Scenario sc = scenario_;
  sc.renderer = "direct";
  sc.render_supersampling = 2;  // 4 instants over the exposure
  SimulationTruth truth;
  testing::TempDir dir;
  Profile p = Recorded(sc, dir, &truth);
  p.estimation.camera.direct.psf_size = 7;
  p.estimation.camera.direct.psf_step_px = 0.5;
  p.estimation.camera.direct.blur_poses = 4;
  const std::vector<double> W_true = direct::DefocusKernel(7, 0.5, sc.render_blur_px);
  Profile given = p;
  given.estimation.camera.direct.psf = W_true;
  auto exposure_of = [](const CalibrationReport& r, double* sigma) -> double {
    *sigma = NAN;
    for (const ParameterEstimate& e : r.parameters)
      if (e.name == "exposure_time") {
        *sigma = e.sigma[0];
        return e.value[0];
      }
    return NAN;
  };
  std::vector<std::string> warnings;
  {
    auto fit = Fit(given, &warnings);
    const CalibrationReport& r = fit->report;
    ExpectWithinFourSigma(r, truth);
    double sigma = NAN;
    const double exposure = exposure_of(r, &sigma);
    RecordProperty("exposure_ms", std::to_string(exposure * 1e3));
    RecordProperty("exposure_sigma_ms", std::to_string(sigma * 1e3));
    RecordProperty("direct_rms_levels", std::to_string(r.residuals.at("direct").rms));
    EXPECT_LE(std::abs(exposure - sc.exposure_s), 4 * sigma) << exposure * 1e3 << " ms, sigma " << sigma * 1e3;
    EXPECT_NEAR(exposure, sc.exposure_s, 0.02e-3) << "the issue's 0.02 ms";
    // Where the noise model is right (the error's own formation, noise of the assumed level) the
    // clustered sigmas are the model's in expectation (ClusteredCovariance): here within 4 standard
    // errors of a variance estimated from K clusters, sqrt(2 / K), half that on a sigma.
    ASSERT_GE(r.clustered.clusters, 16);
    EXPECT_DOUBLE_EQ(r.clustered.window_s, 0.25);
    const double tolerance = 4 * 0.5 * std::sqrt(2.0 / r.clustered.clusters);
    int checked = 0;
    for (const ParameterEstimate& e : r.parameters) {
      if (e.name != "exposure_time" && e.name != "T_cam_imu.translation" && e.name != "timeshift_cam_imu") continue;
      ASSERT_EQ(e.sigma_clustered.size(), e.sigma.size()) << e.name << " has no clustered sigma";
      for (int i = 0; i < e.sigma.size(); ++i, ++checked) {
        RecordProperty("clustered_ratio_" + e.name + "_" + std::to_string(i), std::to_string(e.sigma_clustered[i] / e.sigma[i]));
        EXPECT_NEAR(e.sigma_clustered[i] / e.sigma[i], 1.0, tolerance) << e.name << " " << i;
      }
    }
    EXPECT_EQ(checked, 5);
  }
  auto fit = Fit(p, &warnings);
  const Variable* psf = fit->problem->graph().Find("psf");
  ASSERT_TRUE(psf && psf->size == 49);
  // The variable holds square roots; the kernel normalised to max 1.
  const std::vector<double> W = direct::KernelWeights(std::vector<double>(psf->data, psf->data + 49), false);
  double largest = 0, m2 = 0, m2_true = 0, s = 0, s_true = 0;
  for (int j = 0; j < 7; ++j)
    for (int i = 0; i < 7; ++i) {
      const int k = j * 7 + i;
      largest = std::max(largest, std::abs(W[k] - W_true[k]));
      const double r2 = 0.25 * ((i - 3) * (i - 3) + (j - 3) * (j - 3));
      m2 += W[k] * r2, s += W[k], m2_true += W_true[k] * r2, s_true += W_true[k];
    }
  const double radius_ratio = std::sqrt((m2 / s) / (m2_true / s_true));
  double sigma = NAN;
  const double exposure = exposure_of(fit->report, &sigma);
  RecordProperty("psf_largest_weight_error", std::to_string(largest));
  RecordProperty("psf_radius_ratio", std::to_string(radius_ratio));
  RecordProperty("exposure_with_estimated_psf_ms", std::to_string(exposure * 1e3));
  // Measured: the radius within 0.2 %, but single weights up to 0.25 off (two static views see
  // the board's edges in few directions, so the kernel's shape across them is weakly determined),
  // and t_e 3.050 ms (+1.7 %, against 3.008 ms with the rendering's kernel). The kernel must be the
  // rendering's to 10 % in radius (what of the blur it misses the motion blur takes up), and t_e
  // within 3 %.
  EXPECT_NEAR(radius_ratio, 1.0, 0.1);
  EXPECT_NEAR(exposure, sc.exposure_s, 0.03 * sc.exposure_s);
}

// A stereo rig with the direct error on both cameras, whose sensors differ in noise: 2 grey levels
// on cam0, 5 on cam1 (cam1 11 cm beside cam0, turned by about 1 degree). Each camera's grey-level
// noise is estimated from its own residuals and weights its own pixels (a rig's further cameras
// had the first's), and both cameras' extrinsics are within 4 sigma. The images come from the
// direct error's own formation with the kernel given, so that what remains in the residuals is the
// noise: each estimate is then sqrt(sigma^2 + 1/12) (the 8-bit rounding) up to its sampling error
// (0.2 % over about 10^5 pixels) and the Huber loss's and the kernel's share, which the single
// camera's own-formation test above bounds: 3 %.
TEST_F(DirectCalibrationTest, RigEachCameraGetsItsOwnGreyLevelNoise) {
  Scenario sc = scenario_;
  sc.renderer = "direct";
  sc.render_supersampling = 2;
  ScenarioCamera cam1;
  cam1.camera = sc.camera;
  cam1.camera.name = "cam1";
  const Pose T_cam1_cam0(ExpSO3(Eigen::Vector3d(0.01, -0.015, 0.008)), Eigen::Vector3d(-0.110, 0.001, -0.0005));
  cam1.T_cam_imu = T_cam1_cam0 * sc.T_cam_imu;
  cam1.render_noise = 5.0;
  sc.more_cameras = {cam1};
  SimulationTruth truth;
  testing::TempDir dir;
  Profile p = Recorded(sc, dir, &truth);
  p.data.cameras = {"cam0", "cam1"};
  p.model.imu_effects.insert(p.model.imu_effects.end(), {"cam1.exposure-time", "cam1.vignetting"});  // effects per camera
  DirectErrorOptions& d = p.estimation.camera.direct;
  d.psf_size = 7;
  d.psf_step_px = 0.5;
  d.blur_poses = 4;
  d.psf = direct::DefocusKernel(7, 0.5, sc.render_blur_px);
  std::vector<std::string> warnings;
  auto fit = Fit(p, &warnings);
  for (const auto& w : warnings) EXPECT_EQ(w.find("without motion blur"), std::string::npos) << w;
  const CalibrationReport& r = fit->report;
  ASSERT_EQ(r.cameras.size(), 2u);
  ASSERT_TRUE(r.covariance_ok) << r.covariance_message;
  std::map<std::string, const CalibrationReport::NoiseLevel*> levels;
  for (const auto& n : r.noise_levels) levels[n.kind] = &n;
  const double truths[2] = {sc.render_noise, *cam1.render_noise};
  const char* kinds[2] = {"direct", "cam1.direct"};
  const Pose extrinsics[2] = {truth.T_cam_imu, truth.more_cameras.at(0).T_cam_imu};
  for (int k = 0; k < 2; ++k) {
    SCOPED_TRACE(kinds[k]);
    ASSERT_TRUE(levels.count(kinds[k])) << "no noise level estimated for " << kinds[k];
    const CalibrationReport::NoiseLevel& n = *levels[kinds[k]];
    EXPECT_EQ(n.unit, "levels");
    const double expected = std::sqrt(truths[k] * truths[k] + 1.0 / 12);
    RecordProperty(std::string(kinds[k]) + "_noise_levels", std::to_string(n.estimated));
    EXPECT_NEAR(n.estimated, expected, 0.03 * expected);
    const RigCameraResult& c = r.cameras[k];
    const Eigen::Vector3d dt = c.T_cam_imu.t - extrinsics[k].t;
    const Eigen::Vector3d drot = LogSO3(Eigen::Matrix3d(c.T_cam_imu.R * extrinsics[k].R.transpose()));
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(std::abs(dt[i]), 4 * c.sigma_translation_m[i]) << "translation " << i;
      EXPECT_LE(std::abs(drot[i]), 4 * c.sigma_rotation_rad[i]) << "rotation " << i;
    }
  }
  // The effects listed for the first camera only: cam1's images would be modelled without motion
  // blur (its residual then read 6.3 levels for 5 of noise), and the build says so.
  Profile first_only = p;
  first_only.model.imu_effects = {"exposure-time", "vignetting"};
  std::vector<std::string> said;
  RunCallbacks cb;
  cb.warn = [&said](const std::string& w) { said.push_back(w); };
  const Dataset data = LoadDataset(first_only, registry_, {});
  BuildCalibration(data, first_only, registry_, cb);
  bool told = false;
  for (const auto& w : said)
    told |= w.find("camera 'cam1': the effect exposure-time is estimated for the first camera only") != std::string::npos &&
            w.find("cam1.exposure-time") != std::string::npos;
  EXPECT_TRUE(told) << "no warning that cam1 has no motion blur";
}

// A recording without rests: no frame is static (the slowest corner moves at hundreds of px/s), so
// the PSF cannot come from static frames. By default the direct error then says so and uses the
// default kernel; with the effect psf it estimates the kernel with the moving frames instead
// (their blur's directions differ from frame to frame, the defocus does not), which is then in
// results.json's parameters as the kernel (max 1) with sigmas.
TEST_F(DirectCalibrationTest, WithoutRestsTheDefaultKernelWithAWarningOrTheKernelFromTheMovingFrames) {
  Scenario sc = scenario_;
  sc.trajectory.rests.clear();
  sc.duration_s = 6;
  SimulationTruth truth;
  testing::TempDir dir;
  Profile p = Recorded(sc, dir, &truth);
  std::vector<std::string> warnings;
  auto fit = Fit(p, &warnings);
  bool told = false;
  for (const auto& w : warnings)
    told |= w.find("no static frames to estimate the PSF") != std::string::npos &&
            w.find("direct.psf_sigma_px") != std::string::npos && w.find("direct.psf") != std::string::npos;
  EXPECT_TRUE(told) << "the default kernel was used without the warning";
  for (const ParameterEstimate& e : fit->report.parameters) EXPECT_NE(e.name, "psf") << "a held kernel is not listed";

  p.model.imu_effects.push_back("psf");
  warnings.clear();
  fit = Fit(p, &warnings);
  const CalibrationReport& r = fit->report;
  const ParameterEstimate* psf = nullptr;
  double exposure = NAN;
  for (const ParameterEstimate& e : r.parameters) {
    if (e.name == "psf") psf = &e;
    if (e.name == "exposure_time") exposure = e.value[0];
  }
  ASSERT_TRUE(psf) << "the estimated kernel is in the parameters";
  ASSERT_EQ(psf->value.size(), 25);
  EXPECT_NEAR(psf->value.maxCoeff(), 1.0, 1e-12) << "reported normalised to max 1";
  EXPECT_GE(psf->value.minCoeff(), 0.0);
  for (int k = 0; k < 25; ++k) EXPECT_TRUE(psf->sigma[k] > 0 && psf->sigma[k] < 0.5) << k << ": " << psf->sigma[k];
  ExpectWithinFourSigma(r, truth);
  RecordProperty("exposure_ms", std::to_string(exposure * 1e3));
  // The same 5 % as FromRenderedBlurredImagesWithinItsSigmas, which has static frames.
  EXPECT_NEAR(exposure, sc.exposure_s, 0.05 * sc.exposure_s);
}

// Frames that see the target only at a grazing angle: the direct error leaves them out, and with
// none left it says so, naming the setting (direct.max_view_angle_deg, here 1 degree: every frame
// of the recording is farther from the target's normal than that).
TEST_F(DirectCalibrationTest, TargetSeenOnlyAtAGrazingAngleIsAClearError) {
  Profile p = DirectProfile();
  p.estimation.camera.direct.max_view_angle_deg = 1;
  RunCallbacks cb;
  std::vector<std::string> warnings;
  cb.warn = [&](const std::string& w) { warnings.push_back(w); };
  const Dataset d = LoadDataset(p, registry_, cb);
  try {
    FitCalibration(d, p, registry_, cb);
    FAIL() << "calibrated from grazing views only";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no frame is left for the direct error"), std::string::npos) << m;
    EXPECT_NE(m.find("direct.max_view_angle_deg = 1 degrees from its normal (a grazing view)"), std::string::npos) << m;
  }
  bool warned = false;
  for (const auto& w : warnings) warned |= w.find("direct.max_view_angle_deg") != std::string::npos;
  EXPECT_TRUE(warned) << "the grazing frames were left out without a warning";
}

// An overexposed camera: the print's white at 290 levels clips to 255 over the whole board, so
// the pixels along the edges' white sides are saturated. They are not used (a clipped level says
// nothing of the blur), the direct error says how many, and the calibration from what is left
// stays within 4 sigmas of the truth.
TEST_F(DirectCalibrationTest, SaturatedImagesAreWarnedAboutAndTheirClippedPixelsLeftOut) {
  Scenario sc = scenario_;
  sc.render_white = 290;
  SimulationTruth truth;
  testing::TempDir dir;
  Profile p = Recorded(sc, dir, &truth);
  std::vector<std::string> warnings;
  RunCallbacks cb;
  cb.warn = [&](const std::string& w) { warnings.push_back(w); };
  const Dataset d = LoadDataset(p, registry_, cb);
  ASSERT_TRUE(d.cameras.at(0).detection);
  const DetectionStats& stats = *d.cameras.at(0).detection;
  EXPECT_GT(stats.pixels_saturated, stats.pixels_selected / 10) << "the scene was to be overexposed";
  for (const CameraFrame& f : d.cameras.at(0).frames)
    for (const FramePixel& px : f.pixels) ASSERT_LT(px.level, p.estimation.camera.direct.capture.saturation);
  auto fit = Fit(p, &warnings);
  bool warned = false;
  for (const auto& w : warnings)
    warned |= w.find("are saturated (at or above direct.saturation = 254 levels)") != std::string::npos;
  EXPECT_TRUE(warned) << "no warning about the saturated pixels";
  ExpectWithinFourSigma(fit->report, truth);
  RecordProperty("saturated_fraction", std::to_string(double(stats.pixels_saturated) / stats.pixels_selected));
}

// Images of another size than the camchain's (a camchain from the camera's other mode): every
// image is refused naming its file and both sizes, and the calibration fails saying why, before
// any fit.
TEST_F(DirectCalibrationTest, ImagesOfAnotherSizeThanTheCamchainAreAClearError) {
  testing::TempDir dir;
  std::filesystem::copy(dir_->path(), dir.path(), std::filesystem::copy_options::recursive |
                                                      std::filesystem::copy_options::overwrite_existing);
  const std::filesystem::path camchain = dir.path() / "camchain.yaml";
  ASSERT_TRUE(std::filesystem::exists(camchain));
  std::string text;
  {
    std::ifstream in(camchain);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const size_t at = text.find("752, 480");
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, 8, "640, 480");
  std::ofstream(camchain) << text;
  Profile p = DirectProfile();
  p.data.path = dir.path().string();
  std::vector<std::string> warnings;
  RunCallbacks cb;
  cb.warn = [&](const std::string& w) { warnings.push_back(w); };
  std::string all;
  try {
    const Dataset d = LoadDataset(p, registry_, cb);
    FitCalibration(d, p, registry_, cb);
    FAIL() << "calibrated from images of another size";
  } catch (const Error& e) {
    all = e.what();
  }
  EXPECT_NE(all.find("images could not be used, the first: "), std::string::npos) << all;
  EXPECT_NE(all.find(".png: 752x480, the camchain says 640x480"), std::string::npos) << "the error says why: " << all;
  bool named = false;
  for (const auto& w : warnings) named |= w.find(".png: 752x480, the camchain says 640x480 (frame skipped)") != std::string::npos;
  EXPECT_TRUE(named) << "each skipped image is named in a warning";
}

// Discovery with the direct error: the recording's vignetting (render.h's 1 - 0.25 r^2, black and
// white alike) hidden from the model, and the camera error's own effects vignetting and
// response-gamma as the candidates. Vignetting is named and nothing else: render.h's response is
// linear, so the gamma's score must stay insignificant.
TEST_F(DirectCalibrationTest, DiscoveryNamesTheHiddenVignettingAndNotAGamma) {
  Profile p = DirectProfile();
  p.model.imu_effects = {"exposure-time"};
  const Dataset d = LoadDataset(p, registry_, {});
  DiscoveryOptions options;
  options.candidates = {"vignetting", "response-gamma"};
  const DiscoveryResult r = Discover(d, p, registry_, options, {});
  const std::string summary = FormatDiscoverySummary(r);
  ASSERT_EQ(r.causes, std::vector<std::string>{"vignetting"}) << summary;
  EXPECT_EQ(r.final_report.camera_error, "direct") << summary;
  for (const ParameterEstimate& e : r.final_report.parameters)
    if (e.name == "vignetting") {
      RecordProperty("vignetting", std::to_string(e.value[0]) + " +- " + std::to_string(e.sigma[0]) + ", " +
                                       std::to_string(e.value[1]) + " +- " + std::to_string(e.sigma[1]));
      // The fall-off at the half diagonal, 1 + v0 + v1: render.h's 0.75, within 4 sigma (sigma of
      // the sum at most sigma_v0 + sigma_v1, whatever their correlation).
      EXPECT_NEAR(1 + e.value[0] + e.value[1], 1 - scenario_.render_vignetting, 4 * (e.sigma[0] + e.sigma[1])) << summary;
    }
  ExpectWithinFourSigma(r.final_report, truth_);
}

// vical compare with the direct error: the recording's IMU is ideal (basic), so the intrinsic
// model's 24 further parameters find nothing to fit, and its BIC must be the higher one (it gains
// about chi^2_24 ~ 24 in -2 ln L and pays 24 ln n ~ 290 for n ~ 2 10^5 residuals). Each fit keeps
// the camera error and its effects (exposure-time, vignetting), and the outputs carry its
// grey-level residual: comparison.json's residual_rms.direct_levels, comparison.txt's camera
// column in levels, report.html's table.
TEST_F(DirectCalibrationTest, CompareKeepsTheDirectErrorAndRanksTheModelsByBic) {
  const Profile p = DirectProfile();
  const Dataset d = LoadDataset(p, registry_, {});
  const ModelComparison c = CompareModels(d, p, {"basic", "intrinsic"}, registry_, {});
  ASSERT_EQ(c.rows.size(), 2u);
  for (const ModelComparisonRow& row : c.rows) {
    SCOPED_TRACE(row.imu_model);
    const CalibrationReport& r = row.report;
    EXPECT_TRUE(r.solver.converged) << r.solver.message;
    EXPECT_EQ(r.camera_error, "direct");
    ASSERT_TRUE(r.residuals.count("direct"));
    std::set<std::string> names;
    for (const ParameterEstimate& e : r.parameters) names.insert(e.name);
    EXPECT_TRUE(names.count("exposure_time") && names.count("vignetting")) << "the camera error's effects were kept";
    ExpectWithinFourSigma(r, truth_);
  }
  EXPECT_GT(c.rows[1].num_parameters - c.rows[0].num_parameters, 20);
  RecordProperty("bic_basic", std::to_string(c.rows[0].bic));
  RecordProperty("bic_intrinsic", std::to_string(c.rows[1].bic));
  EXPECT_LT(c.rows[0].bic, c.rows[1].bic);

  testing::TempDir out;
  WriteComparisonOutputs(c, out.path().string());
  const ComparisonFile f = ReadComparisonJson((out.path() / "comparison.json").string());
  ASSERT_EQ(f.models.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(f.models[i].camera_error, "direct");
    EXPECT_NEAR(f.models[i].direct_levels_rms, c.rows[i].report.residuals.at("direct").rms, 1e-9);
    EXPECT_TRUE(std::isnan(f.models[i].reprojection_px_rms)) << "no corner residuals in a direct fit";
  }
  std::ifstream txt(out.path() / "comparison.txt");
  const std::string table((std::istreambuf_iterator<char>(txt)), std::istreambuf_iterator<char>());
  EXPECT_NE(table.find(" levels "), std::string::npos) << table;
  std::ifstream html(out.path() / "report.html");
  const std::string page((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
  EXPECT_NE(page.find("residual_rms/direct_levels"), std::string::npos);
}

// A folder of detected corners (corners.csv, no images) has nothing for the direct error to fit:
// a clear error naming the camera and what is missing, before any fit.
TEST_F(DirectCalibrationTest, CornersWithoutImagesAreRefusedByName) {
  Scenario sc = scenario_;
  sc.render_images = false;
  sc.duration_s = 4;
  SimulationTruth truth;
  testing::TempDir dir;
  Profile p = Recorded(sc, dir, &truth);
  const Dataset d = LoadDataset(p, registry_, {});
  try {
    FitCalibration(d, p, registry_, {});
    FAIL() << "a corners-only recording was calibrated with the direct error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("cam0"), std::string::npos) << m;
    EXPECT_NE(m.find("corners without images"), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace vical


// The direct camera error as a profile selects it (issue 13): `model.camera_error: direct`
// calibrates from the images' grey levels, starting from the corner calibration. The images come
// from core/simulation/render.h (point samples of Target::Reflectance, a Gaussian defocus, motion
// blur as instants over the exposure): an independent renderer, not the direct error's own image
// formation.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/geometry/so3.h"
#include "core/io/asl_writer.h"
#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

const std::string kProfiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";

class DirectCalibrationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    RegisterBuiltinPlugins(&registry_);
    // checkerboard-blur.yaml's camera and motion, 8 s: 3 ms of motion blur, 0.7 px of defocus,
    // vignetting and 2 levels of noise. Its light falling off across the image (fixed to the
    // camera, not to the target) is left out: eq. 19's light lives on the target, and this test
    // is about the geometry and the blur.
    scenario_ = LoadScenario(kProfiles + "scenarios/checkerboard-blur.yaml");
    scenario_.duration_s = 8;
    scenario_.render_light_gradient.setZero();
    static testing::TempDir dir;
    dir_ = &dir;
    const Dataset d = Simulate(scenario_, registry_, 0, &truth_);
    WriteSimulation(scenario_, d, truth_, dir.path().string());
  }

  static Profile DirectProfile() {
    Profile p;
    p.data.path = dir_->path().string();
    p.model.camera_error = "direct";
    p.model.imu_effects = {"exposure-time", "vignetting"};
    DirectErrorOptions& d = p.estimation.camera.direct;
    d.psf_size = 5;
    d.psf_step_px = 0.75;
    d.psf_sigma_px = scenario_.render_blur_px;  // the kernel given: the recording has no static frames
    d.capture.max_pixels = 1500;
    return p;
  }

  static PluginRegistry registry_;
  static Scenario scenario_;
  static SimulationTruth truth_;
  static testing::TempDir* dir_;
};
PluginRegistry DirectCalibrationTest::registry_;
Scenario DirectCalibrationTest::scenario_;
SimulationTruth DirectCalibrationTest::truth_;
testing::TempDir* DirectCalibrationTest::dir_ = nullptr;

// The extrinsics and the time offset within 4 of the estimator's sigmas (with the noise levels
// estimated from the fit: render.h's point samples are not the box-filtered texture, which shows
// as grey-level residuals of about twice the noise on the edges). The exposure
// time within 10 % of the truth: the profile's kernel, a pixel blurred by a Gaussian, is truncated
// at +-1.9 px and its tails (a tenth of the defocus's mass per axis) are taken up by the motion blur;
// on one frame with the kernel exact the direct tests recover t_e to 0.02 ms.
TEST_F(DirectCalibrationTest, FromRenderedBlurredImagesWithinItsSigmas) {
  const Profile p = DirectProfile();
  std::vector<std::string> warnings;
  RunCallbacks cb;
  cb.warn = [&](const std::string& w) { warnings.push_back(w); };
  const Dataset d = LoadDataset(p, registry_, cb);
  size_t pixels = 0, frames = 0;
  for (const CameraFrame& f : d.cameras.at(0).frames)
    if (!f.pixels.empty()) pixels += f.pixels.size(), ++frames;
  ASSERT_GT(frames, 80u) << "the data source was to keep the pixels of the frames with the target";
  RecordProperty("pixels_per_frame", std::to_string(pixels / frames));
  auto fit = FitCalibration(d, p, registry_, cb);
  const CalibrationReport& r = fit->report;
  ASSERT_TRUE(r.solver.converged) << r.solver.message;
  EXPECT_EQ(r.camera_error, "direct");
  ASSERT_TRUE(r.start_fit) << "the direct error starts from the corner calibration";
  EXPECT_EQ(r.start_fit->camera_error, "corner");
  ASSERT_TRUE(r.residuals.count("direct"));
  EXPECT_GT(r.frames_used, 80);
  bool warned = false;
  for (const auto& w : warnings) warned = warned || w.find("no static frames") != std::string::npos;
  EXPECT_TRUE(warned) << "the kernel is not estimated here: a warning must say so";

  ASSERT_TRUE(r.noise_levels_used);
  const double level = 1;  // the sigmas are those of the estimated noise levels
  const Pose err = truth_.T_cam_imu.Inverse() * r.T_cam_imu;
  const Eigen::Vector3d dt = r.T_cam_imu.t - truth_.T_cam_imu.t;
  const Eigen::Vector3d drot = LogSO3(err.R);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LE(std::abs(dt[i]), 4 * level * r.sigma_translation_m[i])
        << "translation " << i << ": " << dt[i] * 1e3 << " mm, sigma " << level * r.sigma_translation_m[i] * 1e3;
    EXPECT_LE(std::abs(drot[i]), 4 * level * r.sigma_rotation_rad[i]) << "rotation " << i;
  }
  const double dshift = r.timeshift_cam_imu_s - truth_.timeshift_cam_imu_s;
  EXPECT_LE(std::abs(dshift), 4 * level * r.sigma_timeshift_s) << dshift * 1e3 << " ms";
  double exposure = NAN;
  for (const ParameterEstimate& e : r.parameters)
    if (e.name == "exposure_time") exposure = e.value[0];
  RecordProperty("exposure_ms", std::to_string(exposure * 1e3));
  RecordProperty("translation_error_mm", std::to_string(dt.norm() * 1e3));
  const Eigen::Vector3d dt_corner = r.start_fit->T_cam_imu.t - truth_.T_cam_imu.t;
  RecordProperty("corner_translation_error_mm", std::to_string(dt_corner.norm() * 1e3));
  EXPECT_NEAR(exposure, scenario_.exposure_s, 0.1 * scenario_.exposure_s);
}

// A folder of detected corners (corners.csv, no images) has nothing for the direct error to fit:
// a clear error naming the camera and what is missing, before any fit.
TEST_F(DirectCalibrationTest, CornersWithoutImagesAreRefusedByName) {
  Scenario sc = scenario_;
  sc.render_images = false;
  sc.duration_s = 4;
  SimulationTruth truth;
  const Dataset sim = Simulate(sc, registry_, 0, &truth);
  testing::TempDir dir;
  WriteSimulation(sc, sim, truth, dir.path().string());
  Profile p = DirectProfile();
  p.data.path = dir.path().string();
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

// Real data: EuRoC imu_april (../shared/data/euroc-imu-april), calibrated from data-driven
// initialisation. Skipped when the folder is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/geometry/so3.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/discovery.h"
#include "core/pipeline/discovery_report.h"
#include "plugins/register_builtins.h"

namespace vical {
namespace {

// The recording with the default profile; skips where ../shared/data is absent.
class EuRoC : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string path = std::string(VICAL_SHARED_DATA) + "/euroc-imu-april";
    if (!std::filesystem::exists(path + "/mav0/cam0/corners.csv"))
      GTEST_SKIP() << "real data not found at " << path << " (../shared/data next to the source tree); skipping";
    RegisterBuiltinPlugins(&registry);
    profile.data.path = path;
    d = LoadDataset(profile, registry, {});
  }
  PluginRegistry registry;
  Profile profile;
  Dataset d;
};

TEST_F(EuRoC, CalibratesImuAprilCloseToThePublishedExtrinsic) {
  const CalibrationReport r = CalibrateDataset(d, profile, registry, {});
  ASSERT_TRUE(r.solver.converged) << r.solver.message;
  ASSERT_TRUE(r.covariance_ok);
  // EuRoC's published T_imu_cam (body <- cam0); published estimates of this rig disagree by
  // 3-8 mm and 0.2-0.35 deg, hence the 1 cm / 0.5 deg bounds of the issue.
  Eigen::Matrix4d T_imu_cam;
  T_imu_cam << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,  //
      0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,                //
      -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,            //
      0, 0, 0, 1;
  const Pose ref = Pose::FromMatrix(T_imu_cam).Inverse();
  const Pose& est = r.T_cam_imu;
  EXPECT_LT((est.t - ref.t).norm(), 0.01);
  EXPECT_LT(RotationAngle(est.R * ref.R.transpose()) * 180 / M_PI, 0.5);
  EXPECT_LT(std::abs(r.timeshift_cam_imu_s), 0.002);
  EXPECT_LT(r.residuals.at("reprojection").rms, 1.0);
  // The corner noise level from the fit's variance components against an independent estimate of
  // it: the corners about each frame's own PnP pose (the initialiser, corrected for the 6 pose
  // parameters per frame), per component. The trajectory the IMU allows can only fit the corners
  // worse than free per-frame poses, so the fit's level is at least that (less 1 %, some 8 standard
  // deviations of either estimate from 3.6e5 components), and for a valid calibration at most
  // validation.max_rms_over_pnp times it.
  const CalibrationReport::NoiseLevel* corners = nullptr;
  for (const auto& n : r.noise_levels)
    if (n.kind == "reprojection") corners = &n;
  ASSERT_NE(corners, nullptr);
  const double pnp_px = r.init.pnp_rms_px / std::sqrt(2.0);
  EXPECT_GE(corners->estimated, 0.99 * pnp_px);
  EXPECT_LE(corners->estimated, profile.validation.max_rms_over_pnp * pnp_px);
  std::printf("EuRoC corner noise: %.4f px from the fit, %.4f px about per-frame PnP poses\n", corners->estimated, pnp_px);
  std::printf("EuRoC: |dt| = %.2f mm, rotation %.3f deg from EuRoC; timeshift %.3f ms; reprojection rms %.3f px\n",
              (est.t - ref.t).norm() * 1e3, RotationAngle(est.R * ref.R.transpose()) * 180 / M_PI,
              r.timeshift_cam_imu_s * 1e3, r.residuals.at("reprojection").rms);
}

// The camera-side candidates on real data: EuRoC's MT9V034 has a global shutter and its camera and
// IMU share a clock, so discovery with every candidate must find neither a rolling shutter nor a
// clock drift; and it still finds the ADIS16448's accelerometer axis displacement (the 2017 paper's
// size effect on this IMU), the real effect beside a camchain that does not fit its images.
TEST_F(EuRoC, DiscoveryFindsNoRollingShutterOrClockDriftOnAGlobalShutterWithASharedClock) {
  const DiscoveryResult r = Discover(d, profile, registry, DiscoveryOptions{}, {});
  const std::string summary = FormatDiscoverySummary(r);
  for (const char* effect : {"rolling-shutter", "time-drift"})
    EXPECT_EQ(std::find(r.causes.begin(), r.causes.end(), effect), r.causes.end()) << effect << "\n" << summary;
  EXPECT_NE(std::find(r.causes.begin(), r.causes.end(), "accel-axis-displacement"), r.causes.end()) << summary;
}

}  // namespace
}  // namespace vical

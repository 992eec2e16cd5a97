// Joint calibration of a rig (issue 14, items 1 and 4): the simulated stereo rig of
// profiles/scenarios/rig-stereo.yaml, and with a second, size-effect IMU
// (rig-stereo-two-imus.yaml), written as ASL folders (mav0/cam0, mav0/cam1, mav0/imu1) and read back
// through the data source; every T_cam_imu, time offset, T_cam1_cam0, T_i_b and intrinsic within 4
// sigma; the joint T_cam1_cam0 against the one two single-camera calibrations imply; tied time
// offsets; cameras that never see the target together; bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/diagnostics/pose_statistics.h"
#include "core/geometry/so3.h"
#include "core/io/kalibr_yaml.h"
#include "core/pipeline/controller.h"
#include "core/pipeline/discovery.h"
#include "core/pipeline/results_reader.h"
#include "core/simulation/simulator.h"
#include "core/simulation/study.h"
#include "core/estimator/functors/imu_mount_stage.h"
#include "core/pipeline/profile.h"
#include "core/util/error.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

using ::testing::HasSubstr;

const std::string kProfiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";

// Error of an estimated transform against the truth, as the covariance measures it: the rotation
// as a left perturbation (radians), the translation additively.
Eigen::Matrix<double, 6, 1> TransformError(const Pose& estimate, const Pose& truth) {
  Eigen::Matrix<double, 6, 1> e;
  e << LogSO3(estimate.R * truth.R.transpose()), estimate.t - truth.t;
  return e;
}

// [rotation, translation] covariance of camera k's T_cam_imu in a fit.
Eigen::Matrix<double, 6, 6> ExtrinsicCovariance(const FittedCalibration& fit, const std::string& prefix) {
  const CovarianceResult& cov = fit.covariance;
  const int r = cov.offsets.at(prefix + "T_cam_imu.rotation"), t = cov.offsets.at(prefix + "T_cam_imu.translation");
  const int index[6] = {r, r + 1, r + 2, t, t + 1, t + 2};
  Eigen::Matrix<double, 6, 6> C;
  for (int a = 0; a < 6; ++a)
    for (int b = 0; b < 6; ++b) C(a, b) = cov.joint(index[a], index[b]);
  return C;
}

class RigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    RegisterBuiltinPlugins(&registry_);
    scenario_ = LoadScenario(kProfiles + "scenarios/rig-stereo.yaml");
  }
  // The scenario's trial written as an ASL folder and loaded by the profile's data source.
  Dataset SimulateAndLoad(const Scenario& sc, int trial, SimulationTruth* truth, Profile* profile) {
    const Dataset simulated = Simulate(sc, registry_, trial, truth);
    const std::string dir = (dir_.path() / ("trial" + std::to_string(trial))).string();
    WriteSimulation(sc, simulated, *truth, dir);
    profile->data.path = dir;
    return LoadDataset(*profile, registry_, {});
  }
  Profile Stereo() const {
    Profile p;
    p.data.cameras = {"cam0", "cam1"};
    return p;
  }
  // Every T_cam_imu and time offset of the rig, and T_cam1_cam0, within 4 sigma of the truth.
  static void ExpectRigWithinFourSigma(const CalibrationReport& r, const SimulationTruth& truth) {
    ASSERT_EQ(r.cameras.size(), 2u);
    ASSERT_TRUE(r.covariance_ok) << r.covariance_message;
    const Pose truths[2] = {truth.T_cam_imu, truth.more_cameras.at(0).T_cam_imu};
    const double shifts[2] = {truth.timeshift_cam_imu_s, truth.more_cameras.at(0).timeshift_cam_imu_s};
    for (int k = 0; k < 2; ++k) {
      const RigCameraResult& c = r.cameras[k];
      SCOPED_TRACE(c.name);
      const Eigen::Matrix<double, 6, 1> e = TransformError(c.T_cam_imu, truths[k]);
      for (int i = 0; i < 3; ++i) {
        EXPECT_LT(std::abs(e[i]), 4 * c.sigma_rotation_rad[i]) << "rotation " << i;
        EXPECT_LT(std::abs(e[3 + i]), 4 * c.sigma_translation_m[i]) << "translation " << i;
      }
      EXPECT_LT(std::abs(c.timeshift_cam_imu_s - shifts[k]), 4 * c.sigma_timeshift_s)
          << c.timeshift_cam_imu_s << " +- " << c.sigma_timeshift_s << ", true " << shifts[k];
    }
    const RigCameraResult& c1 = r.cameras[1];
    ASSERT_TRUE(c1.has_T_cn_cnm1);
    EXPECT_EQ(c1.previous, "cam0");
    const Eigen::Matrix<double, 6, 1> e = TransformError(c1.T_cn_cnm1, truths[1] * truths[0].Inverse());
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(std::abs(e[i]), 4 * c1.sigma_T_cn_cnm1_rotation_rad[i]) << "T_cam1_cam0 rotation " << i;
      EXPECT_LT(std::abs(e[3 + i]), 4 * c1.sigma_T_cn_cnm1_translation_m[i]) << "T_cam1_cam0 translation " << i;
    }
    // The top-level fields are the first camera's.
    EXPECT_TRUE(r.T_cam_imu.Matrix().isApprox(r.cameras[0].T_cam_imu.Matrix()));
    EXPECT_EQ(r.timeshift_cam_imu_s, r.cameras[0].timeshift_cam_imu_s);
  }

  // The error BuildCalibration throws for this data and profile; empty if none.
  std::string BuildError(const Dataset& data, const Profile& p) const {
    try {
      BuildCalibration(data, p, registry_, {});
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }

  PluginRegistry registry_;
  Scenario scenario_;
  testing::TempDir dir_;
};

// Both cameras with their own T_cam_imu and time offset (cam1 exposes 1.5 ms after cam0), through
// the ASL folder; the outputs carry the rig as Kalibr and ../shared/formats.md say.
TEST_F(RigTest, StereoRigEveryTransformAndOffsetWithinFourSigma) {
  SimulationTruth truth;
  Profile profile = Stereo();
  const Dataset d = SimulateAndLoad(scenario_, 0, &truth, &profile);
  ASSERT_EQ(d.cameras.size(), 2u);
  const CalibrationReport r = CalibrateDataset(d, profile, registry_, {});
  ASSERT_TRUE(r.solver.converged) << r.solver.message;
  EXPECT_TRUE(r.valid);
  ExpectRigWithinFourSigma(r, truth);
  EXPECT_EQ(r.cameras[1].clock, "cam1");
  EXPECT_GT(r.cameras[1].frames_used, 500);
  // Each camera's noise estimated on its own (0.5 px in the scenario).
  int corner_levels = 0;
  for (const auto& n : r.noise_levels)
    if (n.kind == "reprojection" || n.kind == "cam1.reprojection") {
      EXPECT_NEAR(n.estimated, 0.5, 0.02) << n.kind;
      ++corner_levels;
    }
  EXPECT_EQ(corner_levels, 2);

  // Outputs: camchain-imucam.yaml with T_cam_imu and timeshift_cam_imu per camera and cam1's
  // T_cn_cnm1; results.json's cameras map.
  const std::string out = (dir_.path() / "out").string();
  WriteCalibrationOutputs(r, out);
  const std::vector<KalibrCamera> chain = ReadKalibrCamchain(out + "/camchain-imucam.yaml");
  ASSERT_EQ(chain.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    ASSERT_TRUE(chain[k].T_cam_imu && chain[k].timeshift_cam_imu) << chain[k].name;
    EXPECT_TRUE(chain[k].T_cam_imu->isApprox(r.cameras[k].T_cam_imu.Matrix(), 1e-12));
    EXPECT_NEAR(*chain[k].timeshift_cam_imu, r.cameras[k].timeshift_cam_imu_s, 1e-15);  // YAML's 16 digits
  }
  EXPECT_FALSE(chain[0].T_cn_cnm1);
  ASSERT_TRUE(chain[1].T_cn_cnm1);
  EXPECT_TRUE(chain[1].T_cn_cnm1->isApprox(r.cameras[1].T_cn_cnm1.Matrix(), 1e-12));
  const ResultsFile results = ReadResultsJson(out + "/results.json");
  ASSERT_EQ(results.cameras.size(), 2u);
  EXPECT_EQ(results.cameras[0].name, "cam0");
  EXPECT_FALSE(results.cameras[0].has_T_cn_cnm1);
  const RigCameraResult& cam1 = results.cameras[1];
  EXPECT_EQ(cam1.name, "cam1");
  EXPECT_EQ(cam1.timeshift_cam_imu_s, r.cameras[1].timeshift_cam_imu_s);
  EXPECT_EQ(cam1.sigma_T_cn_cnm1_translation_m, r.cameras[1].sigma_T_cn_cnm1_translation_m);
  EXPECT_TRUE(cam1.covariance_T_cn_cnm1.isApprox(r.cameras[1].covariance_T_cn_cnm1, 1e-12));
  EXPECT_TRUE(cam1.T_cn_cnm1.Matrix().isApprox(r.cameras[1].T_cn_cnm1.Matrix(), 1e-15));
  EXPECT_EQ(cam1.previous, "cam0");
  EXPECT_EQ(cam1.frames_used, r.cameras[1].frames_used);
  // Every estimated quantity of both cameras is in `parameters` with its sigma.
  std::set<std::string> names;
  for (const auto& p : r.parameters) names.insert(p.name);
  for (const char* n : {"T_cam_imu.rotation", "T_cam_imu.translation", "timeshift_cam_imu", "cam1.T_cam_imu.rotation",
                        "cam1.T_cam_imu.translation", "cam1.timeshift_cam_imu"})
    EXPECT_TRUE(names.count(n)) << n;
}

// An independent path for the corners: both cameras' images rendered (core/simulation/render.h:
// the target's pattern through each lens, supersampled, blurred, noisy) and detected by the AprilGrid
// detector, not projected by the estimator's camera model. Every rig quantity within 4 sigma.
TEST_F(RigTest, StereoRigFromRenderedImagesWithinFourSigma) {
  Scenario sc = scenario_;
  sc.duration_s = 10;
  sc.render_images = true;
  SimulationTruth truth;
  Profile profile = Stereo();
  const Dataset d = SimulateAndLoad(sc, 5, &truth, &profile);
  ASSERT_EQ(d.cameras.size(), 2u);
  for (const CameraStream& c : d.cameras) {
    ASSERT_TRUE(c.detection) << c.name << ": the corners must come from the images";
    EXPECT_GT(c.detection->with_target, 150) << c.name;
  }
  const CalibrationReport r = CalibrateDataset(d, profile, registry_, {});
  ASSERT_TRUE(r.solver.converged) << r.solver.message;
  EXPECT_TRUE(r.valid);
  ExpectRigWithinFourSigma(r, truth);
}

// The joint estimate ties both cameras to one trajectory: its T_cam1_cam0 is more precise than the
// one two single-camera calibrations imply (T_c1_imu T_c0_imu^-1 with their covariances, taken as
// independent). Both agree with the truth within their sigmas.
TEST_F(RigTest, JointCameraToCameraTransformIsMorePreciseThanTwoSingleCalibrations) {
  SimulationTruth truth;
  Profile joint = Stereo();
  const Dataset d = SimulateAndLoad(scenario_, 1, &truth, &joint);
  auto rig = FitCalibration(d, joint, registry_, {});
  const RigCameraResult& c1 = rig->report.cameras.at(1);
  Pose single[2];
  Eigen::Matrix<double, 12, 12> C = Eigen::Matrix<double, 12, 12>::Zero();
  for (int k = 0; k < 2; ++k) {
    Profile one;
    one.data.camera = k == 0 ? "cam0" : "cam1";
    auto fit = FitCalibration(d, one, registry_, {});
    ASSERT_TRUE(fit->report.covariance_ok);
    single[k] = fit->report.T_cam_imu;
    C.block<6, 6>(6 * (1 - k), 6 * (1 - k)) = ExtrinsicCovariance(*fit, "");  // (T_a, T_b) = (cam1, cam0)
  }
  const Pose implied = single[1] * single[0].Inverse();
  const Eigen::Matrix<double, 6, 6> C_implied = ComposedCovariance(single[1], single[0], C);
  const Pose T_true = truth.more_cameras[0].T_cam_imu * truth.T_cam_imu.Inverse();
  const Eigen::Matrix<double, 6, 1> e_joint = TransformError(c1.T_cn_cnm1, T_true), e_implied = TransformError(implied, T_true);
  const char* axes[6] = {"rotation x", "rotation y", "rotation z", "translation x", "translation y", "translation z"};
  std::printf("T_cam1_cam0 sigma, joint / implied by two single calibrations:\n");
  for (int i = 0; i < 6; ++i) {
    const double s_joint = std::sqrt(c1.covariance_T_cn_cnm1(i, i)), s_implied = std::sqrt(C_implied(i, i));
    std::printf("  %-13s %.3g / %.3g = %.3f  (errors %.2f and %.2f sigma)\n", axes[i], s_joint, s_implied,
                s_joint / s_implied, e_joint[i] / s_joint, e_implied[i] / s_implied);
    EXPECT_LT(s_joint, s_implied) << axes[i];
    EXPECT_LT(std::abs(e_joint[i]), 4 * s_joint) << axes[i];
    EXPECT_LT(std::abs(e_implied[i]), 4 * s_implied) << axes[i];
  }
}

// Hardware-triggered cameras: model.tie_time_offsets gives both one offset (one variable, named for
// the first camera); with cameras that do expose together, it is recovered within 4 sigma.
TEST_F(RigTest, TiedTimeOffsetsAreOneVariable) {
  Scenario sc = scenario_;
  sc.more_cameras[0].timeshift_from_first_s = 0;
  SimulationTruth truth;
  Profile profile = Stereo();
  profile.model.tie_time_offsets = {{"cam0", "cam1"}};
  const Dataset d = SimulateAndLoad(sc, 2, &truth, &profile);
  const CalibrationReport r = CalibrateDataset(d, profile, registry_, {});
  ExpectRigWithinFourSigma(r, truth);
  EXPECT_EQ(r.cameras[1].clock, "cam0");
  EXPECT_EQ(r.cameras[1].timeshift_cam_imu_s, r.cameras[0].timeshift_cam_imu_s);
  EXPECT_EQ(r.cameras[1].sigma_timeshift_s, r.cameras[0].sigma_timeshift_s);
  for (const auto& p : r.parameters) EXPECT_NE(p.name, "cam1.timeshift_cam_imu");
  // 'all' ties every camera of the rig.
  profile.model.tie_time_offsets = {{"all"}};
  auto fit = BuildCalibration(d, profile, registry_, {});
  EXPECT_EQ(fit->problem->graph().Find("cam1.timeshift_cam_imu"), nullptr);
  EXPECT_EQ(fit->problem->camera_variables(1).timeshift_cam_imu, fit->problem->camera_variables(0).timeshift_cam_imu);
}

// Cameras with no view in common (cam1 sees the target only in the first half, cam0 only in the
// second): each still gets its T_cam_imu through the IMU trajectory, and the start says so.
TEST_F(RigTest, CamerasThatNeverSeeTheTargetTogetherStillGetTheirTransforms) {
  SimulationTruth truth;
  Profile profile = Stereo();
  Dataset d = SimulateAndLoad(scenario_, 3, &truth, &profile);
  const int64_t middle = (d.imu.samples.front().t_ns + d.imu.samples.back().t_ns) / 2;
  for (auto& f : d.cameras[0].frames)
    if (f.t_ns < middle) f.corners.clear();
  for (auto& f : d.cameras[1].frames)
    if (f.t_ns >= middle) f.corners.clear();
  const CalibrationReport r = CalibrateDataset(d, profile, registry_, {});
  ASSERT_TRUE(r.solver.converged) << r.solver.message;
  ExpectRigWithinFourSigma(r, truth);
  bool said = false;
  for (const auto& w : r.warnings) said = said || w.find("never saw the target together") != std::string::npos;
  EXPECT_TRUE(said);
}

// Bad input: each a clear error naming the camera.
TEST_F(RigTest, BadRigInputIsAClearError) {
  SimulationTruth truth;
  Profile profile = Stereo();
  Dataset d = SimulateAndLoad(scenario_, 4, &truth, &profile);
  Profile unknown = profile;
  unknown.data.cameras = {"cam0", "cam5"};
  EXPECT_THAT(BuildError(d, unknown), HasSubstr("no camera 'cam5' (cameras: cam0, cam1)"));
  Profile tie = profile;
  tie.model.tie_time_offsets = {{"cam0", "cam2"}};
  EXPECT_THAT(BuildError(d, tie), HasSubstr("camera 'cam2' is not one of the calibrated cameras (cam0, cam1)"));
  Dataset blind = d;
  for (auto& f : blind.cameras[1].frames) f.corners.clear();
  EXPECT_THAT(BuildError(blind, profile), HasSubstr("camera 'cam1' has only 0 frames with at least"));
  // A camchain whose cameras differ from the data's: it lists a cam2 the folder does not have.
  std::ofstream(profile.data.path + "/camchain.yaml", std::ios::app)
      << "cam2:\n  camera_model: pinhole\n  distortion_model: equidistant\n  distortion_coeffs: [0, 0, 0, 0]\n"
         "  intrinsics: [460, 460, 376, 240]\n  resolution: [752, 480]\n";
  try {
    LoadDataset(profile, registry_, {});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("mav0/cam2/corners.csv: not found, and there are no images"));
  }
}

// Two IMUs: imu1 (size-effect, 6 cm from imu0, turned by 90 degrees, 3.2 ms behind) gets its mount
// T_i_b, clock and intrinsics; every quantity of the rig within 4 sigma; imu1.yaml and results.json
// carry it.
TEST_F(RigTest, SecondImuGetsItsMountClockAndIntrinsicsWithinFourSigma) {
  const Scenario sc = LoadScenario(kProfiles + "scenarios/rig-stereo-two-imus.yaml");
  Profile profile = LoadProfile(kProfiles + "sim-rig-two-imus.yaml");
  SimulationTruth truth;
  const Dataset d = SimulateAndLoad(sc, 0, &truth, &profile);
  ASSERT_EQ(d.more_imus.size(), 1u);
  const CalibrationReport r = CalibrateDataset(d, profile, registry_, {});
  ASSERT_TRUE(r.solver.converged) << r.solver.message;
  EXPECT_TRUE(r.valid);
  ExpectRigWithinFourSigma(r, truth);
  ASSERT_EQ(r.imus.size(), 1u);
  const RigImuResult& m = r.imus[0];
  const ImuTruth& t = truth.more_imus.at(0);
  EXPECT_EQ(m.name, "imu1");
  EXPECT_EQ(m.imu_model, "size-effect");
  const Eigen::Matrix<double, 6, 1> e = TransformError(m.T_i_b, t.T_i_b);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(e[i]), 4 * m.sigma_rotation_rad[i]) << "T_i_b rotation " << i;
    EXPECT_LT(std::abs(e[3 + i]), 4 * m.sigma_translation_m[i]) << "T_i_b translation " << i;
  }
  EXPECT_LT(std::abs(m.time_offset_s - t.time_offset_s), 4 * m.sigma_time_offset_s)
      << m.time_offset_s << " +- " << m.sigma_time_offset_s;
  // Its intrinsics: every estimated scalar within 4 sigma (CompareRigToTruth lists them).
  std::vector<std::string> names;
  std::vector<double> errors, sigmas;
  CompareRigToTruth(r, truth, &names, &errors, &sigmas);
  int intrinsics = 0;
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_LT(std::abs(errors[i]), 4 * sigmas[i]) << names[i] << ": error " << errors[i] << ", sigma " << sigmas[i];
    intrinsics += names[i].rfind("imu1.", 0) == 0 && names[i].find('[') != std::string::npos;
  }
  EXPECT_EQ(intrinsics, 6 + 6 + 3 + 3);  // accel_M, gyro_M, ry_i, rz_i
  // Its own noise estimated (the reference's and its are different devices).
  bool gyro_level = false;
  for (const auto& n : r.noise_levels)
    if (n.kind == "imu1.gyroscope") {
      gyro_level = true;
      EXPECT_NEAR(n.estimated / (1.6e-4 * std::sqrt(200.0)), 1.0, 0.05);
    }
  EXPECT_TRUE(gyro_level);

  const std::string out = (dir_.path() / "out-two-imus").string();
  WriteCalibrationOutputs(r, out);
  const ResultsFile results = ReadResultsJson(out + "/results.json");
  ASSERT_EQ(results.imus.size(), 1u);
  EXPECT_TRUE(results.imus[0].T_i_b.Matrix().isApprox(m.T_i_b.Matrix(), 1e-12));
  EXPECT_EQ(results.imus[0].sigma_time_offset_s, m.sigma_time_offset_s);
  EXPECT_TRUE(results.imus[0].intrinsics.M_a.isApprox(m.intrinsics.M_a, 1e-12));
  const YAML::Node yaml = YAML::LoadFile(out + "/imu1.yaml");
  ASSERT_TRUE(yaml["imu1"]["T_i_b"]) << "imu1.yaml has no T_i_b";
  EXPECT_NEAR(yaml["imu1"]["T_i_b"][1][3].as<double>(), m.T_i_b.t.y(), 1e-12);
  EXPECT_NEAR(yaml["imu1"]["time_offset"].as<double>(), m.time_offset_s, 1e-12);
  EXPECT_EQ(yaml["imu1"]["model"].as<std::string>(), "scale-misalignment-size-effect");
}

// The simulator's kinematics of a mounted IMU (written for doubles, core/simulation) and the
// estimator's (templated, core/estimator/functors/imu_mount_stage.h) agree.
TEST_F(RigTest, SimulatorAndEstimatorAgreeOnAMountedImusKinematics) {
  ImuKinematics b;
  b.R_target_imu = ExpSO3<double>(Eigen::Vector3d(0.3, -0.2, 1.1));
  b.omega_imu = Eigen::Vector3d(0.8, -1.2, 0.4);
  b.omega_dot_imu = Eigen::Vector3d(-2.0, 0.7, 1.5);
  b.a_target = Eigen::Vector3d(0.4, -0.9, 0.3);
  b.g_target = Eigen::Vector3d(0, 9.80655, 0);
  const Pose T_i_b(ExpSO3<double>(Eigen::Vector3d(0.1, -0.3, 1.5)), Eigen::Vector3d(-0.03, -0.05, -0.009));
  const ImuKinematics i = MountedKinematics(b, T_i_b);
  ImuFrameKinematics<double> kb{b.R_target_imu.transpose() * (b.a_target - b.g_target), b.omega_imu, b.omega_dot_imu};
  const Eigen::Quaterniond q(T_i_b.R);
  const double qv[4] = {q.x(), q.y(), q.z(), q.w()};
  const ImuFrameKinematics<double> ki = MountedImuKinematics<double>(kb, qv, T_i_b.t.data());
  EXPECT_LT((ki.omega - i.omega_imu).norm(), 1e-12);
  EXPECT_LT((ki.omega_dot - i.omega_dot_imu).norm(), 1e-12);
  EXPECT_LT((ki.f0 - i.R_target_imu.transpose() * (i.a_target - i.g_target)).norm(), 1e-12);
}

// Bad input for a second IMU: each a clear error naming the IMU.
TEST_F(RigTest, BadImuInputIsAClearError) {
  const Scenario sc = LoadScenario(kProfiles + "scenarios/rig-stereo-two-imus.yaml");
  Profile profile = LoadProfile(kProfiles + "sim-rig-two-imus.yaml");
  SimulationTruth truth;
  Dataset d = SimulateAndLoad(sc, 1, &truth, &profile);
  Profile unknown = profile;
  unknown.data.imus = {"imu0", "imu7"};
  EXPECT_THAT(BuildError(d, unknown), HasSubstr("no IMU 'imu7' (IMUs: imu0, imu1)"));
  Profile wrong_reference = profile;
  wrong_reference.data.imus = {"imu1", "imu0"};
  EXPECT_THAT(BuildError(d, wrong_reference), HasSubstr("data.imus starts with 'imu1', but the reference IMU"));
  Profile bad_effect = profile;
  bad_effect.model.imus["imu1"].imu_model = "basic";
  EXPECT_THAT(BuildError(d, bad_effect), HasSubstr("model.imus.imu1: "));
  // Recordings that do not overlap in time: imu1's clock a minute later.
  Dataset apart = d;
  for (auto& s : apart.more_imus[0].samples) s.t_ns += 60'000'000'000;
  EXPECT_THAT(BuildError(apart, profile), HasSubstr("the recordings of IMU 'imu1'"));
  EXPECT_THAT(BuildError(apart, profile), HasSubstr("do not overlap in time"));
  // A source that reads one IMU refuses further ones by name.
  Profile bag = profile;
  bag.data.source = "kalibr-folder";
  try {
    LoadDataset(bag, registry_, {});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("reads one IMU; a rig's further IMUs ('imu1', ...)"));
  }
}

// Discovery on a rig (issue 14: candidates per IMU): imu1 is a size-effect device with scale,
// misalignment and axis-displacement errors, declared basic; the reference imu0 is ideal. Discovery
// names exactly imu1's three effects ("imu1.<effect>") and none of the reference's, and its final
// model is imu1 with the size-effect model and those effects.
TEST_F(RigTest, DiscoveryNamesTheEffectsOfTheFurtherImu) {
  const Scenario sc = LoadScenario(kProfiles + "scenarios/rig-stereo-two-imus.yaml");
  SimulationTruth truth;
  const Dataset d = Simulate(sc, registry_, 0, &truth);
  Profile profile;
  profile.data.cameras = {"cam0", "cam1"};
  profile.data.imus = {"imu0", "imu1"};
  const DiscoveryResult r = Discover(d, profile, registry_, DiscoveryOptions{}, {});
  EXPECT_THAT(r.causes, ::testing::UnorderedElementsAre("imu1.gyro-scale-misalignment", "imu1.accel-axis-displacement",
                                                         "imu1.accel-scale-misalignment"));
  ASSERT_EQ(r.final_report.imus.size(), 1u);
  EXPECT_EQ(r.final_report.imus[0].imu_model, "size-effect");
  EXPECT_THAT(r.final_report.imus[0].effects, ::testing::UnorderedElementsAre("gyro-scale-misalignment", "accel-axis-displacement",
                                                                              "accel-scale-misalignment"));
  EXPECT_EQ(r.final_report.imu_model, "basic");  // the reference stays the ideal device it is
}

// Discovery on a rig (candidates per camera): cam1 has a rolling shutter (30 us/row), cam0 a global
// one. Discovery names "cam1.rolling-shutter" alone, and the final model estimates cam1's line
// delay within 4 sigma while cam0 has none.
TEST_F(RigTest, DiscoveryNamesTheEffectOfTheFurtherCamera) {
  Scenario sc = scenario_;
  sc.more_cameras[0].line_delay_s = 3.0e-5;
  const Dataset d = Simulate(sc, registry_, 0, nullptr);
  const DiscoveryResult r = Discover(d, Stereo(), registry_, DiscoveryOptions{}, {});
  EXPECT_THAT(r.causes, ::testing::ElementsAre("cam1.rolling-shutter"));
  bool found = false;
  for (const ParameterEstimate& p : r.final_report.parameters) {
    EXPECT_NE(p.name, "line_delay") << "cam0 is a global shutter";
    if (p.name != "cam1.line_delay") continue;
    found = true;
    EXPECT_LT(std::abs(p.value[0] - 3.0e-5), 4 * p.sigma[0]) << p.value[0] << " +- " << p.sigma[0];
  }
  EXPECT_TRUE(found);
  // A further camera's effect in a profile names a camera of the rig.
  Profile bad = Stereo();
  bad.model.imu_effects = {"cam5.rolling-shutter"};
  EXPECT_THAT(BuildError(d, bad), HasSubstr("'cam5.rolling-shutter' names no further camera of the rig (cam1"));
}

}  // namespace
}  // namespace vical

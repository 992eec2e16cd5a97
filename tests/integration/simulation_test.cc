// End-to-end tests on simulated data: the 2013 paper's simulation, the consistency of simulator
// and estimator, weak excitation and inconsistent data.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include "core/estimator/calibration_problem.h"
#include "core/geometry/so3.h"
#include "core/pipeline/compare.h"
#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "core/simulation/study.h"
#include "core/solver/solver.h"
#include "core/util/error.h"
#include "core/util/time.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

using ::testing::HasSubstr;

const std::string kProfiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";

class SimulationTest : public ::testing::Test {
 protected:
  void SetUp() override { RegisterBuiltinPlugins(&registry_); }
  PluginRegistry registry_;
};

// Section V-A of the 2013 paper: three seeded trials (offsets -8, 0 and +8 ms). Every estimate lies
// within 4 of its reported sigmas, and the sigmas are no worse than the paper's:
// translation [0.38, 0.98, 0.17] mm, rotation below 0.01 deg.
TEST_F(SimulationTest, Paper2013SimulationRecoversExtrinsicsAndTimeOffset) {
  const Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  const Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  const double paper_sigma_t_mm[3] = {0.38, 0.98, 0.17};
  for (int trial : {0, 2, 4}) {
    SimulationTruth truth;
    const Dataset d = Simulate(sc, registry_, trial, &truth);
    const CalibrationReport r = CalibrateDataset(d, profile, registry_, {});
    ASSERT_TRUE(r.solver.converged) << r.solver.message;
    ASSERT_TRUE(r.covariance_ok) << r.covariance_message;
    std::vector<double> err, sigma;
    CompareToTruth(r, truth, &err, &sigma);
    for (size_t i = 0; i < err.size(); ++i) {
      EXPECT_LE(std::abs(err[i]), 4 * sigma[i])
          << "trial " << trial << " " << StudyParameterNames()[i] << " error " << err[i] << " sigma " << sigma[i];
    }
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(r.sigma_translation_m[i] * 1e3, paper_sigma_t_mm[i]);
      EXPECT_LT(r.sigma_rotation_rad[i] * 180 / M_PI, 0.01);
    }
    EXPECT_NEAR(truth.timeshift_cam_imu_s, -0.008 + 0.004 * trial, 1e-12);
    // The initial time offset from cross-correlation is within one IMU period.
    EXPECT_LE(std::abs(r.init.timeshift_cam_imu_s - truth.timeshift_cam_imu_s), 1.0 / sc.imu_rate_hz);
  }
}

// Issue 14: every camera model's intrinsics recovered from simulated recordings through the
// corner error's camera-intrinsics effect, starting from a camchain whose focal lengths are 1 %
// off: within 4 sigma in every trial (the sigmas from the estimator itself; the scenario's 0.5 px
// corner noise is the profile's). For Mei's omni model on this scenario, whose target stays within
// about 25 degrees of the axis, xi and the focal length are nearly one direction: its fits end where
// the Gauss-Newton step is rejected and damped steps gain less than the tolerance (before that
// criterion, Levenberg-Marquardt cycled between the two and did not converge in 3 of 4 trials).
TEST_F(SimulationTest, EveryCameraModelsIntrinsicsAreRecoveredWithinFourSigma) {
  struct Case {
    std::string model, distortion;
    std::vector<double> intrinsics, coeffs;
    int first_focal;  // index of fu in the intrinsics
  };
  const std::vector<Case> cases = {
      {"pinhole", "fov", {460.0, 460.0, 376.0, 240.0}, {0.9}, 0},
      {"omni", "radtan", {0.9, 800.0, 800.0, 376.0, 240.0}, {-0.05, 0.02, 1e-4, -2e-4}, 1},
      {"ds", "none", {-0.18, 0.59, 200.0, 200.0, 376.0, 240.0}, {}, 2},
      {"eucm", "none", {0.63, 1.04, 240.0, 240.0, 376.0, 240.0}, {}, 2},
  };
  const Scenario base = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  profile.model.imu_effects.push_back("camera-intrinsics");
  profile.estimation.estimate_noise = false;
  for (const Case& c : cases) {
    Scenario sc = base;
    sc.camera.camera_model = c.model;
    sc.camera.distortion_model = c.distortion;
    sc.camera.intrinsics = c.intrinsics;
    sc.camera.distortion_coeffs = c.coeffs;
    sc.camchain_intrinsics = c.intrinsics;
    sc.camchain_intrinsics[c.first_focal] *= 1.01;
    sc.camchain_intrinsics[c.first_focal + 1] *= 1.01;
    sc.camchain_distortion_coeffs = c.coeffs;
    const StudyResult r = RunStudy(sc, profile, registry_, 3, nullptr);
    EXPECT_EQ(r.failures, 0) << c.model << "-" << c.distortion;
    for (const TrialResult& t : r.trial_results) {
      EXPECT_TRUE(t.ok) << c.model << "-" << c.distortion << " trial " << t.trial << ": " << t.error;
      int checked = 0;
      for (size_t i = 0; i < t.names.size(); ++i) {
        if (t.names[i].rfind("camera.intrinsics", 0) != 0) continue;
        ++checked;
        EXPECT_LE(std::abs(t.errors[i]), 4 * t.sigmas[i])
            << c.model << "-" << c.distortion << " trial " << t.trial << " " << t.names[i] << " error " << t.errors[i]
            << " sigma " << t.sigmas[i];
      }
      EXPECT_EQ(checked, static_cast<int>(c.intrinsics.size())) << c.model << "-" << c.distortion << ": " << t.error;
    }
  }
}

// The simulator and the estimator use the same measurement models: at the true trajectory and
// calibration, the whitened residuals are the simulated noise, with unit variance. With N
// components the sample variance has a standard deviation of sqrt(2/N); the bounds allow 5 of
// those plus 0.01 for the spline's approximation of the sinusoidal trajectory.
// Rests (trajectory.rests): the motion pauses with continuous acceleration, holds its pose, and
// goes on where it stopped; the analytic derivatives stay those of the pose (central differences,
// step 1e-5 s: the truncation error is below 1e-8 for these amplitudes and frequencies).
TEST(SinusoidTrajectory, RestsHoldThePoseWithExactDerivatives) {
  TrajectoryOptions o;
  o.rests = {{2.0, 1.5}, {5.0, 1.0}};
  o.rest_ramp_s = 0.4;
  TrajectoryOptions moving = o;
  moving.rests.clear();
  const Pose T_cam_imu;
  const SinusoidTrajectory rests(o, T_cam_imu, Eigen::Vector3d::Zero()), plain(moving, T_cam_imu, Eigen::Vector3d::Zero());
  for (double t : {0.5, 1.5}) EXPECT_TRUE((rests.T_target_imu(t).t - plain.T_target_imu(t).t).isZero(0)) << t;
  const auto held = rests.Evaluate(2.0);
  for (double t : {2.0, 2.7, 3.49}) {
    const auto s = rests.Evaluate(t);
    EXPECT_TRUE(s.phi_dot.isZero(1e-15) && s.p_dot.isZero(1e-15) && s.p_ddot.isZero(1e-15)) << t;
    EXPECT_TRUE((s.p - held.p).isZero(1e-15) && (s.phi - held.phi).isZero(1e-15)) << t;
  }
  // After the first rest the motion is 1.5 s (the rest) + 0.4 s (both half ramps) behind.
  for (double t : {4.0, 4.5}) EXPECT_LT((rests.T_target_imu(t).t - plain.T_target_imu(t - 1.9).t).norm(), 1e-12) << t;
  const double h = 1e-5;
  for (double t = 1.5; t < 6.5; t += 0.0371) {
    const auto a = rests.Evaluate(t - h), b = rests.Evaluate(t + h), s = rests.Evaluate(t);
    EXPECT_LT(((b.p - a.p) / (2 * h) - s.p_dot).norm(), 1e-8) << t;
    EXPECT_LT(((b.phi - a.phi) / (2 * h) - s.phi_dot).norm(), 1e-8) << t;
    EXPECT_LT(((b.p_dot - a.p_dot) / (2 * h) - s.p_ddot).norm(), 1e-7) << t;
    EXPECT_LT(((b.phi_dot - a.phi_dot) / (2 * h) - s.phi_ddot).norm(), 1e-7) << t;
  }
}

void ExpectResidualsAtTheTruthArePureNoise(Scenario sc, Profile profile, const PluginRegistry& registry) {
  sc.duration_s = 20;
  sc.noise.gyroscope_random_walk = 1e-12;  // constant biases, known to the test
  sc.noise.accelerometer_random_walk = 1e-12;
  SimulationTruth truth;
  const Dataset d = Simulate(sc, registry, 1, &truth);

  InitialEstimate init;
  init.T_cam_imu = truth.T_cam_imu;
  init.timeshift_cam_imu_s = truth.timeshift_cam_imu_s;
  init.gravity_target = truth.gravity_target;
  init.gyro_bias = sc.gyro_bias;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int i = 0; i < d.target->num_points(); ++i) centre += d.target->Point(i) / d.target->num_points();
  const SinusoidTrajectory traj(sc.trajectory, sc.T_cam_imu, centre);
  const int64_t t0 = d.imu.samples.front().t_ns;
  for (size_t i = 0; i < d.cameras[0].frames.size(); ++i) {
    FramePose fp;
    fp.frame_index = static_cast<int>(i);
    fp.t_ns = d.cameras[0].frames[i].t_ns;
    fp.T_target_cam = traj.T_target_imu(NsToSeconds(fp.t_ns + SecondsToNs(init.timeshift_cam_imu_s) - t0)) *
                      truth.T_cam_imu.Inverse();
    init.frame_poses.push_back(fp);
  }
  profile.model.imu_model = sc.imu_model;
  auto imu_model = CreateImuModel(profile, registry);
  imu_model->SetIntrinsics(truth.imu_intrinsics);
  auto cam_error = registry.CreateCameraError("corner");
  CalibrationProblem problem(d, 0, init, profile.estimation, imu_model.get(), cam_error.get());
  // The pose spline through the true trajectory, sampled densely (keeps the R_ref the factors
  // were built with; no smoothing: the samples determine every knot); biases at their values.
  std::vector<int64_t> t;
  std::vector<Pose> T;
  for (int64_t tn = problem.pose().spline.t0_ns(); tn < problem.pose().spline.end_ns(); tn += 1'000'000) {
    t.push_back(tn);
    T.push_back(traj.T_target_imu(NsToSeconds(tn - t0)));
  }
  FitPoseSpline(t, T, problem.mutable_pose(), 1e-12);
  for (int i = 0; i < problem.mutable_accel_bias()->num_knots(); ++i) problem.mutable_accel_bias()->knot_vector(i) = sc.accel_bias;
  // (The gyro bias spline was set to init.gyro_bias by the problem.)

  const auto residuals = EvaluateResiduals(problem.graph());
  std::map<std::string, std::pair<double, long>> acc;
  for (size_t i = 0; i < residuals.size(); ++i) {
    const Factor& f = problem.graph().factors()[i];
    if (f.measurement_dim == 0) continue;
    for (double r : residuals[i]) {
      acc[f.kind].first += r * r;
      acc[f.kind].second += 1;
    }
  }
  // The profile's corner sigma (0.5 px) equals the scenario's pixel noise.
  for (const auto& [kind, a] : acc) {
    const double var = a.first / a.second;
    EXPECT_NEAR(var, 1.0, 5 * std::sqrt(2.0 / a.second) + 0.01) << sc.imu_model << " " << kind << " (" << a.second << " components)";
  }
  EXPECT_EQ(acc.size(), 3u);
}

TEST_F(SimulationTest, ResidualsAtTheTruthArePureNoise) {
  ExpectResidualsAtTheTruthArePureNoise(LoadScenario(kProfiles + "scenarios/paper-2013.yaml"),
                                        LoadProfile(kProfiles + "sim-paper-2013.yaml"), registry_);
}

// The same with the size-effect model and random intrinsics of every group: if the simulator
// and the factors disagreed on any term, the residuals would not be white noise of unit variance.
TEST_F(SimulationTest, ResidualsAtTheTruthArePureNoiseWithRandomIntrinsics) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.imu_model = "size-effect";
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  auto& x = sc.imu_intrinsics;
  x.M_a << 1 + 0.02 * n(rng), 0, 0, 0.003 * n(rng), 1 + 0.02 * n(rng), 0, 0.003 * n(rng), 0.003 * n(rng), 1 + 0.02 * n(rng);
  x.M_g << 1 + 0.02 * n(rng), 0, 0, 0.003 * n(rng), 1 + 0.02 * n(rng), 0, 0.003 * n(rng), 0.003 * n(rng), 1 + 0.02 * n(rng);
  x.C_gyro_i = ExpSO3<double>(Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.005);
  x.A = Eigen::Matrix3d::NullaryExpr([&] { return 1e-3 * n(rng); });
  x.r_y = Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.01;
  x.r_z = Eigen::Vector3d(n(rng), n(rng), n(rng)) * 0.01;
  Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  profile.model.imu_effects = {"accel-scale-misalignment", "gyro-scale-misalignment", "gyro-accel-rotation",
                               "g-sensitivity", "accel-axis-displacement"};
  ExpectResidualsAtTheTruthArePureNoise(sc, profile, registry_);
}

// The size-effect model on the multi-sensor device recovers every parameter (extrinsics, time
// offset and all five intrinsic groups) within 4 of its sigmas.
TEST_F(SimulationTest, NoiseLevelsAreEstimatedFromTheFitAndReplaceAPessimisticProfile) {
  // 0.3 px corners, a profile saying 1 px (Kalibr's default). The estimate's relative standard
  // deviation is 1/sqrt(2 redundancy), about 0.3 % for some 50000 free corner components: 3 % is
  // ten of them. With the estimate the sigmas are those of a profile that knew the noise.
  const Scenario sc = LoadScenario(kProfiles + "scenarios/noise-0.3px.yaml");
  const Dataset d = Simulate(sc, registry_, 0, nullptr);
  const Profile pessimistic = LoadProfile(kProfiles + "sim-pessimistic-noise.yaml");
  ASSERT_TRUE(pessimistic.estimation.estimate_noise);
  const CalibrationReport r = CalibrateDataset(d, pessimistic, registry_, {});
  ASSERT_TRUE(r.noise_levels_used);
  std::map<std::string, CalibrationReport::NoiseLevel> levels;
  for (const auto& n : r.noise_levels) levels[n.kind] = n;
  ASSERT_EQ(levels.size(), 3u);
  EXPECT_EQ(levels["reprojection"].assumed, 1.0);
  EXPECT_NEAR(levels["reprojection"].estimated, 0.3, 0.03 * 0.3);
  EXPECT_LT(levels["reprojection"].redundancy, levels["reprojection"].components);  // the fit absorbs some
  EXPECT_NEAR(levels["gyroscope"].estimated / levels["gyroscope"].assumed, 1.0, 0.03);
  EXPECT_NEAR(levels["accelerometer"].estimated / levels["accelerometer"].assumed, 1.0, 0.03);
  Profile knowing = pessimistic;
  knowing.estimation.camera.sigma_px = 0.3;
  knowing.estimation.estimate_noise = false;
  const CalibrationReport k = CalibrateDataset(d, knowing, registry_, {});
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.sigma_translation_m[i], k.sigma_translation_m[i], 0.05 * k.sigma_translation_m[i]);
    EXPECT_NEAR(r.sigma_rotation_rad[i], k.sigma_rotation_rad[i], 0.05 * k.sigma_rotation_rad[i]);
  }
  // Without the estimate the profile's 1 px inflates the sigmas: by 1/0.3 where the corners alone
  // determine a quantity, less where the IMU shares it (measured 1.5-1.9 for the translation).
  Profile assumed = pessimistic;
  assumed.estimation.estimate_noise = false;
  const CalibrationReport a = CalibrateDataset(d, assumed, registry_, {});
  for (int i = 0; i < 3; ++i) EXPECT_GT(a.sigma_translation_m[i], 1.3 * k.sigma_translation_m[i]) << i;
}

TEST_F(SimulationTest, SizeEffectModelRecoversAllIntrinsics) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/nav-grade-multi-sensor.yaml");
  sc.duration_s = 40;
  SimulationTruth truth;
  const Dataset d = Simulate(sc, registry_, 0, &truth);
  const CalibrationReport r = CalibrateDataset(d, LoadProfile(kProfiles + "sim-size-effect.yaml"), registry_, {});
  ASSERT_TRUE(r.solver.converged && r.covariance_ok);
  std::vector<std::string> names = StudyParameterNames();
  std::vector<double> err, sigma, e2, s2;
  std::vector<std::string> n2;
  CompareToTruth(r, truth, &err, &sigma);
  CompareImuIntrinsics(r, truth, &n2, &e2, &s2);
  EXPECT_EQ(n2.size(), 6u + 6u + 3u + 9u + 3u + 3u);
  names.insert(names.end(), n2.begin(), n2.end());
  err.insert(err.end(), e2.begin(), e2.end());
  sigma.insert(sigma.end(), s2.begin(), s2.end());
  for (size_t i = 0; i < err.size(); ++i)
    EXPECT_LE(std::abs(err[i]), 4 * sigma[i]) << names[i] << " error " << err[i] << " sigma " << sigma[i];
  // The lever arms are resolved to better than a millimetre.
  for (const auto& p : r.parameters)
    if (p.name == "imu.ry_i" || p.name == "imu.rz_i") EXPECT_LT(p.sigma.maxCoeff(), 1e-3) << p.name;
}

// The comparison runs nested models: each adds parameters and cannot end at a higher cost.
TEST_F(SimulationTest, CompareNestedModels) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/nav-grade-multi-sensor.yaml");
  sc.duration_s = 15;
  const Dataset d = Simulate(sc, registry_, 1, nullptr);
  const ModelComparison c =
      CompareModels(d, LoadProfile(kProfiles + "sim-paper-2013.yaml"), {"basic", "intrinsic", "size-effect"}, registry_, {});
  ASSERT_EQ(c.rows.size(), 3u);
  EXPECT_EQ(c.rows[1].num_parameters - c.rows[0].num_parameters, 6 + 6 + 3 + 9);
  EXPECT_EQ(c.rows[2].num_parameters - c.rows[1].num_parameters, 6);
  for (size_t i = 1; i < 3; ++i)
    EXPECT_LE(c.rows[i].report.solver.final_cost, c.rows[i - 1].report.solver.final_cost * (1 + 1e-6)) << c.rows[i].imu_model;
  // This device has 1 cm lever arms: modelling them is worth its 6 parameters by BIC.
  EXPECT_LT(c.rows[2].bic, c.rows[1].bic);
  EXPECT_NE(FormatComparisonTable(c).find("size-effect"), std::string::npos);
}

// With the noise levels estimated per fit (the default), each model is weighted with its own
// sigmas: a model that leaves signal raises them and lowers its cost, so the comparison must use
// the likelihood with its normalisation. On a device with a 2.7 % gyroscope scale error and 1 cm
// lever arms, basic cannot model either: its BIC is the highest, size-effect's the lowest.
TEST_F(SimulationTest, CompareRanksByLikelihoodWhenEachFitEstimatesItsNoise) {
  const Dataset d = Simulate(LoadScenario(kProfiles + "scenarios/effects/two-effects.yaml"), registry_, 0, nullptr);
  const ModelComparison c = CompareModels(d, Profile{}, {"basic", "intrinsic", "size-effect"}, registry_, {});
  ASSERT_EQ(c.rows.size(), 3u);
  for (const auto& row : c.rows) {
    ASSERT_TRUE(row.report.noise_levels_used) << row.imu_model;
    EXPECT_EQ(row.num_noise_levels, static_cast<int>(row.report.noise_levels.size()));
    EXPECT_NE(row.neg2_log_likelihood, 2 * row.report.solver.final_cost);
  }
  EXPECT_LT(c.rows[2].bic, c.rows[1].bic);
  EXPECT_LT(c.rows[1].bic, c.rows[0].bic);
  // basic's gyroscope level is estimated far above the device's: the normalisation is what ranks it.
  EXPECT_GT(c.rows[0].neg2_log_likelihood, c.rows[1].neg2_log_likelihood);
}

// The directions of the 2017 paper's Table IV, which also follow from theory: an unmodelled effect
// biases the extrinsics by far more than their sigma (a frame definition or a scale error does not
// average out), and every parameter the device does not need widens the sigmas (nested models: the
// marginal covariance can only grow). So the matching model is the most accurate one:
//   navigation-grade multi-sensor IMU (1 cm axis displacement): size-effect; the others are biased;
//   consumer single-chip IMU (1-3 % scales, no displacement): intrinsic; basic is biased and
//     size-effect has a wider translation sigma;
//   factory-calibrated IMU: basic, with the narrowest sigmas.
TEST_F(SimulationTest, TheModelMatchingTheDeviceGivesTheMostAccurateExtrinsics) {
  const Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  auto run = [&](const std::string& device) {
    Scenario sc = LoadScenario(kProfiles + "scenarios/" + device + ".yaml");
    sc.duration_s = 30;
    SimulationTruth truth;
    const Dataset d = Simulate(sc, registry_, 0, &truth);
    const ModelComparison c = CompareModels(d, profile, {"basic", "intrinsic", "size-effect"}, registry_, {});
    // Per model: the largest |error| / sigma over translation and rotation, and the sigmas.
    std::map<std::string, double> worst_z;
    std::map<std::string, Eigen::Vector3d> sigma_t;
    for (const auto& row : c.rows) {
      EXPECT_TRUE(row.report.solver.converged && row.report.covariance_ok) << device << " " << row.imu_model;
      std::vector<double> e, s;
      CompareToTruth(row.report, truth, &e, &s);
      double z = 0;
      for (int i = 0; i < 6; ++i) z = std::max(z, std::abs(e[i]) / s[i]);
      worst_z[row.imu_model] = z;
      sigma_t[row.imu_model] = row.report.sigma_translation_m;
    }
    return std::make_pair(worst_z, sigma_t);
  };
  {
    const auto [z, sigma] = run("nav-grade-multi-sensor");
    EXPECT_LE(z.at("size-effect"), 4.0);
    EXPECT_GT(z.at("basic"), 10.0);
    EXPECT_GT(z.at("intrinsic"), 10.0);
  }
  {
    const auto [z, sigma] = run("consumer-single-chip");
    EXPECT_LE(z.at("intrinsic"), 4.0);
    EXPECT_GT(z.at("basic"), 10.0);
    EXPECT_GT(sigma.at("size-effect").x(), sigma.at("intrinsic").x());
  }
  {
    const auto [z, sigma] = run("factory-calibrated");
    EXPECT_LE(z.at("basic"), 4.0);
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(sigma.at("basic")[i], sigma.at("intrinsic")[i]) << i;
      EXPECT_LT(sigma.at("intrinsic")[i], sigma.at("size-effect")[i]) << i;
    }
  }
}

// Detected versus supplied corners: a simulated recording written as rendered images (no
// corners.csv) is loaded by the asl data source, which detects the AprilGrid; calibrating from
// those detections gives the T_cam_imu and time offset of calibrating from the true corners of the
// same frames and points, within the reported sigma (the detector's ~0.07 px error against the
// 0.5 px the profile assumes).
TEST_F(SimulationTest, CalibratingFromRenderedImagesMatchesTheTrueCorners) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.duration_s = 15;
  sc.pixel_noise_px = 0.0;  // the in-memory corners are the true projections
  sc.render_images = true;
  SimulationTruth truth;
  const Dataset exact = Simulate(sc, registry_, 0, &truth);
  testing::TempDir dir;
  WriteSimulation(sc, exact, truth, dir.path().string());
  ASSERT_FALSE(std::filesystem::exists(dir.path() / "mav0" / "cam0" / "corners.csv"));
  std::vector<std::string> warnings;
  const Dataset detected = LoadDataset([&] {
    Profile p;
    p.data.path = dir.path().string();
    return p;
  }(), registry_, {nullptr, [&](const std::string& w) { warnings.push_back(w); }});
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  // The true corners of exactly the detected frames and points (a corner detected within a pixel of
  // the image border that the simulator counts as outside is dropped from both).
  Dataset detected_kept = detected;
  Dataset truth_corners = detected;
  const auto& ex = exact.cameras.at(0).frames;
  auto& dk = detected_kept.cameras.at(0).frames;
  auto& tc = truth_corners.cameras.at(0).frames;
  ASSERT_EQ(ex.size(), tc.size());
  size_t corners = 0, dropped = 0;
  for (size_t i = 0; i < tc.size(); ++i) {
    std::map<int, Eigen::Vector2d> exact_uv;
    for (const auto& c : ex[i].corners) exact_uv[c.point_id] = c.uv;
    dk[i].corners.clear();
    tc[i].corners.clear();
    for (const auto& c : detected.cameras.at(0).frames[i].corners) {
      const auto it = exact_uv.find(c.point_id);
      if (it == exact_uv.end()) {
        ++dropped;
        continue;
      }
      EXPECT_LT((c.uv - it->second).norm(), 1.0) << "frame " << i << " id " << c.point_id;
      dk[i].corners.push_back(c);
      tc[i].corners.push_back({c.point_id, it->second});
      ++corners;
    }
  }
  EXPECT_LE(dropped, corners / 1000 + 5);
  EXPECT_GT(corners, 0.8 * truth.corners) << "most visible corners are detected";
  const Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  const CalibrationReport a = CalibrateDataset(detected_kept, profile, registry_, {});
  const CalibrationReport b = CalibrateDataset(truth_corners, profile, registry_, {});
  ASSERT_TRUE(a.covariance_ok && b.covariance_ok);
  const Eigen::Vector3d dt = a.T_cam_imu.t - b.T_cam_imu.t;
  const Eigen::Vector3d dr = LogSO3(a.T_cam_imu.R * b.T_cam_imu.R.transpose());
  for (int i = 0; i < 3; ++i) {
    EXPECT_LE(std::abs(dt[i]), a.sigma_translation_m[i]) << "translation " << i;
    EXPECT_LE(std::abs(dr[i]), a.sigma_rotation_rad[i]) << "rotation " << i;
  }
  EXPECT_LE(std::abs(a.timeshift_cam_imu_s - b.timeshift_cam_imu_s), a.sigma_timeshift_s);
  std::printf("detected %zu corners in %zu frames; translation difference %.4f %.4f %.4f mm (sigma %.3f %.3f %.3f)\n",
              corners, tc.size(), dt.x() * 1e3, dt.y() * 1e3, dt.z() * 1e3, a.sigma_translation_m.x() * 1e3,
              a.sigma_translation_m.y() * 1e3, a.sigma_translation_m.z() * 1e3);
}

// Bad images in a recording: a truncated PNG, a missing file and an image of the wrong size are each
// named in a warning; their frames stay (without corners) and the other frames are detected.
TEST_F(SimulationTest, BadImagesAreNamedAndSkipped) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.duration_s = 3;
  sc.render_images = true;
  SimulationTruth truth;
  const Dataset d = Simulate(sc, registry_, 0, &truth);
  testing::TempDir dir;
  WriteSimulation(sc, d, truth, dir.path().string());
  const auto& frames = d.cameras.at(0).frames;
  ASSERT_GE(frames.size(), 10u);
  const auto image = [&](size_t i) { return dir.path() / "mav0" / "cam0" / "data" / (std::to_string(frames[i].t_ns) + ".png"); };
  std::filesystem::resize_file(image(2), 100);  // truncated
  std::filesystem::remove(image(4));            // listed but missing
  ASSERT_TRUE(cv::imwrite(image(6).string(), cv::Mat(100, 120, CV_8UC1, cv::Scalar(128))));  // another size
  std::vector<std::string> warnings;
  Profile p;
  p.data.path = dir.path().string();
  const Dataset loaded = LoadDataset(p, registry_, {nullptr, [&](const std::string& w) { warnings.push_back(w); }});
  std::string all;
  for (const auto& w : warnings) all += w + "\n";
  EXPECT_THAT(all, HasSubstr(image(2).filename().string() + ": PNG cannot be decoded (truncated data)"));
  EXPECT_THAT(all, HasSubstr(image(4).filename().string() + ": listed in"));
  EXPECT_THAT(all, HasSubstr(image(6).filename().string() + ": 120x100, the camchain says 752x480"));
  EXPECT_THAT(all, HasSubstr("3 of " + std::to_string(frames.size()) + " images"));
  const auto& got = loaded.cameras.at(0).frames;
  ASSERT_EQ(got.size(), frames.size());
  for (size_t i : {2u, 4u, 6u}) EXPECT_TRUE(got[i].corners.empty()) << i;
  int detected = 0;
  for (const auto& f : got) detected += f.corners.empty() ? 0 : 1;
  EXPECT_GE(detected, static_cast<int>(frames.size()) - 3 - 2);
}

// Weak excitation: barely any rotation leaves the translation of T_cam_imu undetermined; the
// run says which parameters are poorly determined instead of failing.
TEST_F(SimulationTest, WeakMotionNamesThePoorlyDeterminedParameters) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.duration_s = 20;
  sc.trajectory.rotation_amplitude_deg = Eigen::Vector3d(0.1, 0.1, 0.1);
  SimulationTruth truth;
  const Dataset d = Simulate(sc, registry_, 2, &truth);
  Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  profile.init.T_cam_imu = truth.T_cam_imu;  // cross-correlation has too little rotation to work with
  profile.init.timeshift_cam_imu_s = 0.0;
  std::vector<std::string> warnings;
  const CalibrationReport r = CalibrateDataset(d, profile, registry_, {nullptr, [&](const std::string& w) { warnings.push_back(w); }});
  std::string all;
  for (const auto& w : warnings) all += w + "\n";
  // The warning is the covariance speaking: the translation sigma exceeds the 1 cm limit.
  EXPECT_GT(r.sigma_translation_m.maxCoeff(), 0.01) << r.sigma_translation_m.transpose();
  EXPECT_THAT(all, HasSubstr("weak excitation"));
  EXPECT_THAT(all, HasSubstr("T_cam_imu translation"));
}

// A user-given trajectory (timestamped poses, fitted with a spline) drives the simulator as well.
TEST_F(SimulationTest, UserGivenTrajectoryFromPoses) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.duration_s = 20;
  testing::TempDir dir;
  const std::string csv = (dir.path() / "poses.csv").string();
  {
    const SinusoidTrajectory source(sc.trajectory, sc.T_cam_imu, Eigen::Vector3d(0.3, 0.3, 0));
    std::ofstream out(csv);
    out << "# t [s], p_x, p_y, p_z [m], q_x, q_y, q_z, q_w (T_target_imu)\n";
    for (int i = 0; i <= 25 * 100; ++i) {  // 25 s at 100 Hz
      const double t = i * 0.01;
      const Pose T = source.T_target_imu(t);
      const Eigen::Quaterniond q(T.R);
      out << t << "," << T.t.x() << "," << T.t.y() << "," << T.t.z() << "," << q.x() << "," << q.y() << "," << q.z()
          << "," << q.w() << "\n";
    }
  }
  sc.trajectory.poses_csv = csv;
  SimulationTruth truth;
  const Dataset d = Simulate(sc, registry_, 4, &truth);
  EXPECT_GT(truth.mean_angular_rate_deg_s, 20.0);
  const CalibrationReport r = CalibrateDataset(d, LoadProfile(kProfiles + "sim-paper-2013.yaml"), registry_, {});
  std::vector<double> err, sigma;
  CompareToTruth(r, truth, &err, &sigma);
  for (size_t i = 0; i < err.size(); ++i) EXPECT_LE(std::abs(err[i]), 4 * sigma[i]) << StudyParameterNames()[i];
  sc.duration_s = 30;  // longer than the poses
  EXPECT_THROW(Simulate(sc, registry_, 0, nullptr), Error);
}

// vical's covariance (block-accumulated J^T J, CHOLMOD) agrees with ceres::Covariance on the same problem.
TEST_F(SimulationTest, CovarianceMatchesCeresCovariance) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.duration_s = 8;
  SimulationTruth truth;
  const Dataset d = Simulate(sc, registry_, 3, &truth);
  const Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  const InitialEstimate init = Initialize(d, 0, profile.init, nullptr);
  auto imu_model = registry_.CreateImuModel("basic");
  auto cam_error = registry_.CreateCameraError("corner");
  CalibrationProblem problem(d, 0, init, profile.estimation, imu_model.get(), cam_error.get());
  Solve(&problem.graph(), profile.solver, nullptr);
  const CovarianceResult mine = ComputeCovariance(problem.graph());
  const CovarianceResult ref = ComputeCovarianceReference(problem.graph());
  ASSERT_TRUE(mine.ok && ref.ok);
  for (const char* name : {"T_cam_imu.rotation", "T_cam_imu.translation", "timeshift_cam_imu"}) {
    const Eigen::MatrixXd& a = mine.blocks.at(name);
    const Eigen::MatrixXd& b = ref.blocks.at(name);
    EXPECT_LE((a - b).norm(), 1e-6 * b.norm()) << name << "\n" << a << "\nvs\n" << b;
  }
}

// vical's Levenberg-Marquardt on the normal equations (the default backend) against Ceres' from the
// same start, on the 2013 paper's scenario with the intrinsic model: the same optimum, and the
// covariance that comes with the solve is the one computed afresh at its estimate. Also from a
// heavily damped start (lambda 100 x diag(H): four shortened steps, then the undamped certificate), and
// deterministic: the same start gives bit-identical estimates.
TEST_F(SimulationTest, NormalEquationsSolverReachesCeresOptimumWithItsCovariance) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.duration_s = 12;
  const Dataset d = Simulate(sc, registry_, 5, nullptr);
  Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  const InitialEstimate init = Initialize(d, 0, profile.init, nullptr);
  auto imu_model = registry_.CreateImuModel("intrinsic");
  auto cam_error = registry_.CreateCameraError("corner");
  auto build = [&]() {
    return std::make_unique<CalibrationProblem>(d, 0, init, profile.estimation, imu_model.get(), cam_error.get());
  };
  auto estimate = [](const EstimatorGraph& g) {
    std::vector<double> x;
    for (const Variable& v : g.variables()) x.insert(x.end(), v.data, v.data + v.size);
    return x;
  };

  SolverOptions ceres_options = profile.solver;
  ceres_options.backend = SolverBackend::kCeres;
  auto reference = build();
  const SolverSummary ref = Solve(&reference->graph(), ceres_options, nullptr);
  ASSERT_TRUE(ref.converged) << ref.message;
  const CovarianceResult ref_cov = ComputeCovariance(reference->graph());
  ASSERT_TRUE(ref_cov.ok) << ref_cov.message;

  SolverOptions damped = profile.solver;
  damped.initial_trust_region_radius = 1e-2;
  for (const SolverOptions& options : {profile.solver, damped}) {
    SCOPED_TRACE("initial trust region radius " + std::to_string(options.initial_trust_region_radius));
    ASSERT_EQ(options.backend, SolverBackend::kNormalEquations);
    auto mine = build();
    CovarianceResult cov;
    const SolverSummary s = Solve(&mine->graph(), options, nullptr, {}, &cov);
    ASSERT_TRUE(s.converged) << s.message;
    EXPECT_EQ(s.num_parameters, ref.num_parameters);
    EXPECT_EQ(s.num_residuals, ref.num_residuals);
    EXPECT_NEAR(s.initial_cost, ref.initial_cost, 1e-9 * ref.initial_cost);
    // Both stop where one more step gains at most function_tolerance x cost: the costs agree to
    // twice that, every calibration parameter to 0.1 of its sigma (sqrt(2 x 2e-8 x cost) ~ 0.03
    // sigma along any direction for the cost here, ~1e4).
    EXPECT_NEAR(s.final_cost, ref.final_cost, 2 * profile.solver.function_tolerance * ref.final_cost);
    ASSERT_TRUE(cov.ok) << cov.message;
    ASSERT_EQ(cov.names, ref_cov.names);
    for (const std::string& name : cov.names) {
      const Variable* a = mine->graph().Find(name);
      const Variable* b = reference->graph().Find(name);
      const Eigen::VectorXd sigma = ref_cov.joint.diagonal().segment(ref_cov.offsets.at(name), ref_cov.tangent_sizes.at(name)).cwiseSqrt();
      if (a->manifold == ManifoldKind::kRotation) {
        const Eigen::Map<const Eigen::Vector4d> qa(a->data), qb(b->data);
        EXPECT_LE(2 * std::acos(std::min(1.0, std::abs(qa.dot(qb)))), 0.1 * sigma.minCoeff()) << name;
      } else if (a->manifold == ManifoldKind::kEuclidean) {
        for (int i = 0; i < a->size; ++i) EXPECT_LE(std::abs(a->data[i] - b->data[i]), 0.1 * sigma[i]) << name << "[" << i << "]";
      }
    }
    // The solve's covariance is the one at its estimate, from the same linearisation.
    const CovarianceResult again = ComputeCovariance(mine->graph());
    ASSERT_TRUE(again.ok);
    EXPECT_LE((cov.joint - again.joint).norm(), 1e-12 * again.joint.norm());
    EXPECT_LE((cov.gradient - again.gradient).norm(), 1e-12 * std::max(1.0, again.gradient.norm()));
    // And the marginals agree with Ceres' path to the optimum's tolerance.
    EXPECT_LE((cov.joint - ref_cov.joint).norm(), 1e-3 * ref_cov.joint.norm());
    // Deterministic.
    auto twin = build();
    Solve(&twin->graph(), options, nullptr);
    EXPECT_EQ(estimate(twin->graph()), estimate(mine->graph()));
  }
}

TEST_F(SimulationTest, NonOverlappingTimeRangesAreRefused) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.duration_s = 10;
  Dataset d = Simulate(sc, registry_, 0, nullptr);
  for (auto& f : d.cameras[0].frames) f.t_ns += 3600LL * kNanosPerSecond;  // an hour later
  const Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  try {
    CalibrateDataset(d, profile, registry_, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("does not overlap the IMU time range"));
  }
}

TEST_F(SimulationTest, TooFewFramesWithTheTargetAreRefused) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.duration_s = 10;
  Dataset d = Simulate(sc, registry_, 0, nullptr);
  for (size_t i = 5; i < d.cameras[0].frames.size(); ++i) d.cameras[0].frames[i].corners.clear();
  const Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  try {
    CalibrateDataset(d, profile, registry_, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("has only 5 frames with at least 6 target corners; at least 10 are needed"));
  }
}

}  // namespace
}  // namespace vical

namespace vical {
namespace {

// Frames whose corners are all some pixels off (a wrong id offset, a glitch) but whose poses still
// look plausible to the initialiser are rejected after the fit, listed, and the warning names the
// profile's ratio.
TEST_F(SimulationTest, FramesWithOutlyingResidualsAreRejectedAfterTheFit) {
  Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
  sc.duration_s = 15;
  const Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  SimulationTruth truth;
  Dataset d = Simulate(sc, registry_, 0, &truth);
  auto& frames = d.cameras.at(0).frames;
  std::set<size_t> shifted;
  for (size_t i = 60; i < frames.size() && shifted.size() < 4; i += 40)
    if (frames[i].corners.size() > 20) {
      shifted.insert(i);
      for (auto& c : frames[i].corners) c.uv += Eigen::Vector2d(6.0, -4.0);  // 7.2 px
    }
  ASSERT_EQ(shifted.size(), 4u);
  const CalibrationReport r = CalibrateDataset(d, profile, registry_, {});
  std::set<size_t> rejected;
  for (const auto& f : r.init.rejected_frames) rejected.insert(static_cast<size_t>(f.frame_index));
  EXPECT_EQ(rejected, shifted);
  char expected[128];
  std::snprintf(expected, sizeof expected, "(more than %g times the median frame's RMS)",
                profile.validation.max_frame_rms_ratio);
  EXPECT_TRUE(std::any_of(r.warnings.begin(), r.warnings.end(),
                          [&](const std::string& w) { return w.find(expected) != std::string::npos; }))
      << "no warning with " << expected;
  EXPECT_TRUE(r.valid) << (r.invalid_reasons.empty() ? "" : r.invalid_reasons.front());
}

}  // namespace
}  // namespace vical

// Camera calibration (`vical calibrate-cameras`, core/pipeline/camera_calibration.h): on rigs of
// views drawn by tests/support/stereo_views.h (every camera model, with gross detection errors),
// against OpenCV's own calibration of the same corners (cv::calibrateCamera, cv::fisheye: an
// independent implementation of the same maximum-likelihood problem), on the real stereo sequence
// ../shared/data/euroc-cam-april against EuRoC's published values, and on bad input.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "core/geometry/so3.h"
#include "core/io/kalibr_yaml.h"
#include "core/pipeline/camera_calibration.h"
#include "core/pipeline/controller.h"
#include "core/util/error.h"
#include "plugins/register_builtins.h"
#include "tests/support/stereo_views.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

namespace fs = std::filesystem;

class CameraCalibration : public ::testing::Test {
 protected:
  void SetUp() override {
    RegisterBuiltinPlugins(&registry_);
    KalibrTarget t;
    t.target_type = "aprilgrid";
    t.values = {{"tagRows", 6}, {"tagCols", 6}, {"tagSize", 0.088}, {"tagSpacing", 0.3}};
    target_ = registry_.CreateTarget(t);
  }
  CameraModelPtr Model(const std::string& projection, const std::string& distortion, std::vector<double> intrinsics,
                       std::vector<double> coeffs, int w = 752, int h = 480) const {
    KalibrCamera k;
    k.name = "cam";
    k.camera_model = projection;
    k.distortion_model = distortion;
    k.intrinsics = std::move(intrinsics);
    k.distortion_coeffs = std::move(coeffs);
    k.width = w;
    k.height = h;
    return registry_.CreateCameraModel(k);
  }
  // The model as a camchain without intrinsics gives it: what calibrate-cameras starts from.
  CameraModelPtr Uncalibrated(const CameraModelPtr& m) const { return Model(m->projection_name(), m->distortion_name(), {}, {}, m->width(), m->height()); }

  PluginRegistry registry_;
  TargetPtr target_;
};

Pose StereoTransform() {  // cam1 <- cam0: 11 cm to the side, slightly rotated
  return Pose(ExpSO3<double>(Eigen::Vector3d(0.01, -0.02, 0.005)), Eigen::Vector3d(-0.11, 0.002, -0.001));
}

// Every parameter's error against the truth in units of its sigma.
void ExpectWithinFourSigma(const CameraCalibrationResult& r, const std::vector<CameraModelPtr>& truths,
                           const std::vector<Pose>& T_cn_c0, std::vector<double>* z = nullptr) {
  ASSERT_TRUE(r.covariance_ok) << r.covariance_message;
  for (size_t c = 0; c < truths.size(); ++c) {
    const CalibratedCamera& cal = r.cameras[c];
    SCOPED_TRACE(cal.name + " " + cal.model->name());
    for (size_t i = 0; i < truths[c]->intrinsics().size(); ++i) {
      const double e = cal.model->intrinsics()[i] - truths[c]->intrinsics()[i];
      EXPECT_LT(std::abs(e), 4 * cal.intrinsics_sigma[i]) << "intrinsic " << i << ": " << cal.model->intrinsics()[i]
                                                          << " +- " << cal.intrinsics_sigma[i] << ", true "
                                                          << truths[c]->intrinsics()[i];
      if (z) z->push_back(e / cal.intrinsics_sigma[i]);
    }
    for (size_t i = 0; i < truths[c]->distortion().size(); ++i) {
      const double e = cal.model->distortion()[i] - truths[c]->distortion()[i];
      EXPECT_LT(std::abs(e), 4 * cal.distortion_sigma[i]) << "distortion " << i << ": " << cal.model->distortion()[i]
                                                          << " +- " << cal.distortion_sigma[i] << ", true "
                                                          << truths[c]->distortion()[i];
      if (z) z->push_back(e / cal.distortion_sigma[i]);
    }
    if (c == 0) continue;
    ASSERT_TRUE(cal.T_cn_c0.has_value());
    const Eigen::Vector3d dr = LogSO3(cal.T_cn_c0->R * T_cn_c0[c].R.transpose());
    const Eigen::Vector3d dt = cal.T_cn_c0->t - T_cn_c0[c].t;
    for (int i = 0; i < 3; ++i) {
      const double sr = std::sqrt(cal.covariance_T_cn_c0(i, i)), st = std::sqrt(cal.covariance_T_cn_c0(3 + i, 3 + i));
      EXPECT_LT(std::abs(dr[i]), 4 * sr) << "rotation axis " << i;
      EXPECT_LT(std::abs(dt[i]), 4 * st) << "translation axis " << i;
      if (z) z->push_back(dr[i] / sr), z->push_back(dt[i] / st);
    }
  }
}

TEST_F(CameraCalibration, EveryCameraModelOfAStereoRigIsRecoveredWithinFourSigmaAndGrossErrorsAreRejected) {
  struct Case {
    std::string projection, distortion;
    std::vector<double> f0, k0, f1, k1;
    int width = 752, height = 480;
    bool wide = false;  // views reaching the image's edges (a fisheye's shape shows only beyond 80 degrees)
  };
  // The unified family's (omni, ds, eucm) extra parameters show only at wide angles (at a field of
  // view of 90 degrees xi and the focal length trade off within the noise): fisheye lenses there,
  // as they are used.
  const std::vector<Case> cases = {
      {"pinhole", "radtan", {458, 457, 367, 248}, {-0.28, 0.074, 2e-4, 2e-5}, {457, 456, 380, 255}, {-0.283, 0.075, -1e-4, -4e-5}},
      {"pinhole", "equidistant", {300, 301, 370, 242}, {0.01, -0.01, 0.005, -0.002}, {302, 300, 378, 238}, {0.012, -0.008, 0.004, -0.001}},
      {"pinhole", "fov", {420, 421, 372, 245}, {0.9}, {418, 419, 377, 236}, {0.92}},
      {"omni", "radtan", {0.9, 440, 442, 375, 240}, {-0.1, 0.02, 1e-4, -2e-4}, {0.95, 450, 449, 371, 244}, {-0.12, 0.03, 0, 1e-4}},
      {"ds", "none", {-0.2, 0.58, 230, 231, 374, 238}, {}, {-0.18, 0.6, 228, 227, 369, 243}, {}},
      {"eucm", "none", {0.6, 1.1, 240, 241, 376, 241}, {}, {0.62, 1.05, 242, 240, 373, 239}, {}},
  };
  for (const Case& cs : cases) {
    SCOPED_TRACE(cs.projection + "-" + cs.distortion + " " + std::to_string(cs.width) + "x" + std::to_string(cs.height));
    const std::vector<CameraModelPtr> truths = {Model(cs.projection, cs.distortion, cs.f0, cs.k0, cs.width, cs.height),
                                                Model(cs.projection, cs.distortion, cs.f1, cs.k1, cs.width, cs.height)};
    const std::vector<Pose> T_cn_c0 = {Pose(), StereoTransform()};
    testing::StereoViewsOptions o;
    o.views = 60;
    o.distance_min_m = cs.wide ? 0.25 : 0.35;
    o.distance_max_m = cs.wide ? 0.6 : 1.0;
    o.image_fraction = cs.wide ? 0.95 : 0.7;
    o.outlier_fraction = 0.005;
    o.seed = 7;
    std::vector<std::array<int64_t, 3>> placed;
    const Dataset d = testing::StereoViews(truths, T_cn_c0, {Uncalibrated(truths[0]), Uncalibrated(truths[1])}, target_, o,
                                           &placed);
    const CameraCalibrationResult r = CalibrateCameras(d, {});
    ASSERT_EQ(r.cameras.size(), 2u);
    ExpectWithinFourSigma(r, truths, T_cn_c0);
    // Every gross error found; at most a few good corners taken for one (p = 1e-4 of ~7000).
    std::set<std::array<int64_t, 3>> found;
    for (size_t c = 0; c < 2; ++c)
      for (const auto& x : r.cameras[c].rejected) found.insert({static_cast<int64_t>(c), x.t_ns, x.point_id});
    int hit = 0;
    for (const auto& p : placed) hit += found.count(p) ? 1 : 0;
    EXPECT_EQ(hit, static_cast<int>(placed.size())) << "of the gross errors placed";
    EXPECT_LE(found.size() - hit, 5u) << "good corners rejected";
    // The noise the corners were given, from the residuals (0.3 px; ~7000 corners: 1 % standard error).
    for (size_t c = 0; c < 2; ++c) EXPECT_NEAR(r.cameras[c].sigma_px, o.noise_px, 0.05 * o.noise_px);
  }
}

TEST_F(CameraCalibration, ALensTheViewsDoNotDetermineIsSaidSo) {
  // TUM-VI's 190-degree fisheyes as basalt calibrates them (double sphere, 512 x 512), seen out to
  // the image's edges at 0.25 to 0.6 m: up to 80 degrees off the axis, xi = -0.18, alpha = 0.59,
  // f = 158 and xi = 0.30, alpha = 0.72, f = 251 map rays to within 0.04 px, and these views fit
  // both to within 0.02 %. Either minimum may come out (which one depends on the noise); the
  // calibration must say that two minima fit equally well and give the other, and one of the two
  // must be the truth's (within 4 of the estimate's sigmas: both are fitted to the same corners).
  const std::vector<CameraModelPtr> truths = {Model("ds", "none", {-0.18, 0.59, 158, 158, 256, 255}, {}, 512, 512),
                                              Model("ds", "none", {-0.19, 0.59, 157, 157, 254, 256}, {}, 512, 512)};
  testing::StereoViewsOptions o;
  o.views = 60;
  o.distance_min_m = 0.25;
  o.distance_max_m = 0.6;
  o.image_fraction = 0.95;
  o.seed = 10;
  const Dataset d = testing::StereoViews(truths, {Pose(), StereoTransform()}, {Uncalibrated(truths[0]), Uncalibrated(truths[1])},
                                         target_, o);
  const CameraCalibrationResult r = CalibrateCameras(d, {});
  for (size_t c = 0; c < 2; ++c) {
    const CalibratedCamera& cal = r.cameras[c];
    SCOPED_TRACE(cal.name);
    ASSERT_EQ(cal.alternative_intrinsics.size(), 6u) << "the second minimum not found";
    bool said = false;
    for (const auto& h : cal.hints) said = said || h.find("fit these views equally well") != std::string::npos;
    EXPECT_TRUE(said);
    auto within = [&](const std::vector<double>& x) {
      for (size_t i = 0; i < 6; ++i)
        if (!(std::abs(x[i] - truths[c]->intrinsics()[i]) < 4 * cal.intrinsics_sigma[i])) return false;
      return true;
    };
    EXPECT_TRUE(within(cal.model->intrinsics()) || within(cal.alternative_intrinsics))
        << "neither minimum is the truth's: " << cal.model->intrinsics()[0] << " / " << cal.alternative_intrinsics[0];
    EXPECT_FALSE(within(cal.model->intrinsics()) && within(cal.alternative_intrinsics)) << "the two are one minimum";
  }
}

TEST_F(CameraCalibration, SigmasAreConsistentOverTrials) {
  // Mean squared normalised error of every parameter over 10 trials: 1 for consistent sigmas.
  // 10 trials x 22 parameters; the mean of 220 squared unit normals has a standard deviation of
  // 0.095, and the parameters of one trial correlate, hence the band 0.5 to 1.6.
  const std::vector<CameraModelPtr> truths = {Model("pinhole", "radtan", {458, 457, 367, 248}, {-0.28, 0.074, 2e-4, 2e-5}),
                                              Model("pinhole", "radtan", {457, 456, 380, 255}, {-0.283, 0.075, -1e-4, -4e-5})};
  const std::vector<Pose> T_cn_c0 = {Pose(), StereoTransform()};
  std::vector<double> z;
  for (unsigned trial = 0; trial < 10; ++trial) {
    testing::StereoViewsOptions o;
    o.views = 25;
    o.seed = 100 + trial;
    const Dataset d = testing::StereoViews(truths, T_cn_c0, {Uncalibrated(truths[0]), Uncalibrated(truths[1])}, target_, o);
    ExpectWithinFourSigma(CalibrateCameras(d, {}), truths, T_cn_c0, &z);
  }
  double mean = 0;
  for (double x : z) mean += x * x;
  mean /= static_cast<double>(z.size());
  EXPECT_GT(mean, 0.5);
  EXPECT_LT(mean, 1.6);
}

TEST_F(CameraCalibration, TheCamchainWrittenIsReadBackByACameraImuCalibration) {
  const std::vector<CameraModelPtr> truths = {Model("pinhole", "radtan", {458, 457, 367, 248}, {-0.28, 0.074, 2e-4, 2e-5}),
                                              Model("pinhole", "radtan", {457, 456, 380, 255}, {-0.283, 0.075, -1e-4, -4e-5})};
  testing::StereoViewsOptions o;
  o.views = 20;
  const Dataset d = testing::StereoViews(truths, {Pose(), StereoTransform()}, {Uncalibrated(truths[0]), Uncalibrated(truths[1])},
                                         target_, o);
  const CameraCalibrationResult r = CalibrateCameras(d, {});
  testing::TempDir dir;
  WriteCameraCalibration(r, d, dir.path().string());
  for (const char* f : {"camchain.yaml", "cameras.json", "summary.txt", "rejected-corners.csv"})
    EXPECT_TRUE(fs::exists(dir.path() / f)) << f;
  const auto cams = ReadKalibrCamchain((dir.path() / "camchain.yaml").string());  // intrinsics required
  ASSERT_EQ(cams.size(), 2u);
  for (size_t c = 0; c < 2; ++c) {
    const CameraModelPtr m = registry_.CreateCameraModel(cams[c]);
    for (size_t i = 0; i < 4; ++i) EXPECT_NEAR(m->intrinsics()[i], r.cameras[c].model->intrinsics()[i], 1e-9);
    for (size_t i = 0; i < 4; ++i) EXPECT_NEAR(m->distortion()[i], r.cameras[c].model->distortion()[i], 1e-12);
  }
  EXPECT_FALSE(cams[0].T_cn_cnm1.has_value());
  EXPECT_EQ(cams[0].cam_overlaps, std::vector<int>{1});
  EXPECT_EQ(cams[1].cam_overlaps, std::vector<int>{0});
  ASSERT_TRUE(cams[1].T_cn_cnm1.has_value());
  EXPECT_LT((*cams[1].T_cn_cnm1 - r.cameras[1].T_cn_cnm1->Matrix()).norm(), 1e-12);
}

TEST_F(CameraCalibration, ThreeCamerasChainTheirTransformsWithPropagatedSigmas) {
  // T_cn_cnm1 of camera 2 is camera 2's transform from camera 1, its covariance propagated from
  // both cameras' transforms to camera 0: the errors against the truth within 4 sigma of it.
  const auto m = Model("pinhole", "radtan", {458, 457, 367, 248}, {-0.28, 0.074, 2e-4, 2e-5});
  const std::vector<CameraModelPtr> truths = {m, m, m};
  const Pose T_c1_c0 = StereoTransform();
  const Pose T_c2_c1(ExpSO3<double>(Eigen::Vector3d(-0.01, 0.015, 0.0)), Eigen::Vector3d(-0.09, -0.003, 0.002));
  const std::vector<Pose> T_cn_c0 = {Pose(), T_c1_c0, T_c2_c1 * T_c1_c0};
  testing::StereoViewsOptions o;
  o.views = 40;
  const Dataset d = testing::StereoViews(truths, T_cn_c0, {Uncalibrated(m), Uncalibrated(m), Uncalibrated(m)}, target_, o);
  const CameraCalibrationResult r = CalibrateCameras(d, {});
  ExpectWithinFourSigma(r, truths, T_cn_c0);
  const CalibratedCamera& c2 = r.cameras[2];
  ASSERT_TRUE(c2.T_cn_cnm1.has_value());
  const Eigen::Vector3d dr = LogSO3(c2.T_cn_cnm1->R * T_c2_c1.R.transpose());
  const Eigen::Vector3d dt = c2.T_cn_cnm1->t - T_c2_c1.t;
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(dr[i]), 4 * std::sqrt(c2.covariance_T_cn_cnm1(i, i)));
    EXPECT_LT(std::abs(dt[i]), 4 * std::sqrt(c2.covariance_T_cn_cnm1(3 + i, 3 + i)));
  }
  // The chain's covariance is not camera 2's transform from camera 0's: a baseline between two
  // cameras is known better than the sum of both baselines.
  EXPECT_LT(c2.covariance_T_cn_cnm1(3, 3), c2.covariance_T_cn_c0(3, 3));
}

// --- bad input ------------------------------------------------------------------------------------

TEST_F(CameraCalibration, ACameraThatNeverSeesTheTargetIsNamed) {
  const auto m = Model("pinhole", "radtan", {458, 457, 367, 248}, {-0.28, 0.074, 2e-4, 2e-5});
  testing::StereoViewsOptions o;
  o.views = 10;
  Dataset d = testing::StereoViews({m, m}, {Pose(), StereoTransform()}, {Uncalibrated(m), Uncalibrated(m)}, target_, o);
  for (auto& f : d.cameras[1].frames) f.corners.clear();
  try {
    CalibrateCameras(d, {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera 'cam1' never sees the target"), std::string::npos) << e.what();
  }
}

TEST_F(CameraCalibration, CamerasThatNeverShareAViewAreNamed) {
  const auto m = Model("pinhole", "radtan", {458, 457, 367, 248}, {-0.28, 0.074, 2e-4, 2e-5});
  testing::StereoViewsOptions o;
  o.views = 10;
  Dataset d = testing::StereoViews({m, m}, {Pose(), StereoTransform()}, {Uncalibrated(m), Uncalibrated(m)}, target_, o);
  for (auto& f : d.cameras[1].frames) f.t_ns += 25'000'000;  // half a frame later: never in cam0's views
  try {
    CalibrateCameras(d, {});
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("camera 'cam1' never sees the target in the same view as camera 'cam0'"), std::string::npos) << w;
  }
}

// An ASL folder for a camera calibration: camchain.yaml (models only), target.yaml, corners.
class CameraCalibrationFolder : public CameraCalibration {
 protected:
  void Write(const std::string& camchain, const std::vector<std::string>& cameras) {
    std::ofstream(dir_.path() / "camchain.yaml") << camchain;
    std::ofstream(dir_.path() / "target.yaml")
        << "target_type: aprilgrid\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n";
    const auto m = Model("pinhole", "radtan", {458, 457, 367, 248}, {-0.28, 0.074, 2e-4, 2e-5});
    testing::StereoViewsOptions o;
    o.views = 12;
    const Dataset d = testing::StereoViews({m, m}, {Pose(), StereoTransform()}, {m, m}, target_, o);
    for (size_t c = 0; c < cameras.size(); ++c) {
      const fs::path cam = dir_.path() / "mav0" / cameras[c];
      fs::create_directories(cam);
      std::ofstream list(cam / "data.csv"), corners(cam / "corners.csv");
      list << "#timestamp [ns],filename\n";
      corners << "#timestamp [ns],point_id,u [px],v [px]\n";
      for (const auto& f : d.cameras[c % 2].frames) {
        list << f.t_ns << "," << f.t_ns << ".png\n";
        for (const auto& x : f.corners) corners << f.t_ns << "," << x.point_id << "," << x.uv.x() << "," << x.uv.y() << "\n";
      }
    }
  }
  Dataset Load() {
    Profile p;
    p.data.path = dir_.path().string();
    LoadOptions lo;
    lo.cameras_only = true;
    return LoadDataset(p, registry_, {}, lo);
  }
  testing::TempDir dir_;
};

const char* kStereoCamchain =
    "cam0:\n  camera_model: pinhole\n  distortion_model: radtan\n  resolution: [752, 480]\n"
    "cam1:\n  camera_model: pinhole\n  distortion_model: radtan\n  resolution: [752, 480]\n";

TEST_F(CameraCalibrationFolder, LoadsWithoutImuAndIntrinsicsAndCalibrates) {
  Write(kStereoCamchain, {"cam0", "cam1"});
  const Dataset d = Load();
  ASSERT_EQ(d.cameras.size(), 2u);
  EXPECT_TRUE(d.imu.samples.empty());
  const CameraCalibrationResult r = CalibrateCameras(d, {});
  EXPECT_NEAR(r.cameras[0].model->intrinsics()[0], 458, 5);
  EXPECT_NEAR(r.cameras[1].T_cn_cnm1->t.norm(), StereoTransform().t.norm(), 0.005);
}

TEST_F(CameraCalibrationFolder, ACamchainCameraTheDataDoNotHaveIsNamed) {
  Write(kStereoCamchain, {"cam0"});
  try {
    Load();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cam1"), std::string::npos) << e.what();
  }
}

TEST_F(CameraCalibrationFolder, ACameraOfTheDataTheCamchainDoesNotListIsWarnedAbout) {
  Write("cam0:\n  camera_model: pinhole\n  distortion_model: radtan\n  resolution: [752, 480]\n", {"cam0", "cam1"});
  Profile p;
  p.data.path = dir_.path().string();
  LoadOptions lo;
  lo.cameras_only = true;
  std::vector<std::string> warnings;
  RunCallbacks cb;
  cb.warn = [&](const std::string& w) { warnings.push_back(w); };
  const Dataset d = LoadDataset(p, registry_, cb, lo);
  EXPECT_EQ(d.cameras.size(), 1u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("mav0/cam1"), std::string::npos) << warnings[0];
  EXPECT_NE(warnings[0].find("camchain"), std::string::npos) << warnings[0];
}

TEST_F(CameraCalibrationFolder, AModelAndDistortionThatDoNotCombineAreNamed) {
  Write("cam0:\n  camera_model: ds\n  distortion_model: radtan\n  resolution: [752, 480]\n", {"cam0"});
  try {
    Load();
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("camchain.yaml: camera 'cam0'"), std::string::npos) << w;
    EXPECT_NE(w.find("ds-radtan"), std::string::npos) << w;
  }
}

TEST_F(CameraCalibrationFolder, ACameraImuCalibrationStillNeedsTheIntrinsics) {
  Write(kStereoCamchain, {"cam0", "cam1"});
  std::ofstream(dir_.path() / "imu.yaml") << "accelerometer_noise_density: 0.002\naccelerometer_random_walk: 3e-3\n"
                                                      "gyroscope_noise_density: 1.7e-4\ngyroscope_random_walk: 2e-5\nupdate_rate: 200\n";
  Profile p;
  p.data.path = dir_.path().string();
  try {
    LoadDataset(p, registry_, {});
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("camchain.yaml"), std::string::npos) << w;
    EXPECT_NE(w.find("intrinsics"), std::string::npos) << w;
  }
}

// --- real data: EuRoC cam_april ------------------------------------------------------------------

class EurocCamApril : public CameraCalibration {
 protected:
  void SetUp() override {
    CameraCalibration::SetUp();
    path_ = std::string(VICAL_SHARED_DATA) + "/euroc-cam-april";
    if (!fs::exists(path_ + "/mav0/cam1/corners.csv"))
      GTEST_SKIP() << "real data not found at " << path_ << " (../shared/data next to the source tree); skipping";
  }
  Dataset Load(const std::string& distortion = "radtan") {
    Profile p;
    p.data.path = path_;
    if (distortion != "radtan") {  // the same corners with another distortion model
      dir_ = std::make_unique<testing::TempDir>();
      std::ifstream in(path_ + "/camchain.yaml");
      std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      for (size_t at; (at = text.find("radtan")) != std::string::npos;) text.replace(at, 6, distortion);
      std::ofstream(dir_->path() / "camchain.yaml") << text;
      p.data.camchain = (dir_->path() / "camchain.yaml").string();
    }
    LoadOptions lo;
    lo.cameras_only = true;
    return LoadDataset(p, registry_, {}, lo);
  }
  std::string path_;
  std::unique_ptr<testing::TempDir> dir_;
};

// The corners of one camera as OpenCV's calibration takes them.
void OpenCvPoints(const Dataset& d, size_t camera, std::vector<std::vector<cv::Point3f>>* object,
                  std::vector<std::vector<cv::Point2f>>* image) {
  for (const auto& f : d.cameras[camera].frames) {
    if (f.corners.size() < 8) continue;
    object->emplace_back();
    image->emplace_back();
    for (const auto& c : f.corners) {
      const Eigen::Vector3d p = d.target->Point(c.point_id);
      object->back().emplace_back(p.x(), p.y(), p.z());
      image->back().emplace_back(c.uv.x(), c.uv.y());
    }
  }
}

TEST_F(EurocCamApril, EachCameraAloneAgreesWithOpenCvsCalibrationOfTheSameCorners) {
  // The same maximum-likelihood problem solved by an independent implementation: one camera, all
  // its corners (no rejection: outlier_p so small that no corner fails the test), radtan as
  // OpenCV's (k1, k2, p1, p2) with k3 = 0, equidistant as cv::fisheye's (k1..k4). Both minimise the
  // same sum of squared pixel errors; at convergence they agree far within the estimate's sigma:
  // 0.05 sigma allows for their stopping rules, and any difference in the model shows as several
  // sigmas.
  CameraCalibrationOptions options;
  options.outlier_p = 0;
  options.solver.function_tolerance = 1e-14;
  options.solver.parameter_tolerance = 1e-14;
  options.solver.max_iterations = 200;
  for (const std::string distortion : {"radtan", "equidistant"}) {
    const Dataset all = Load(distortion);
    for (size_t c = 0; c < 2; ++c) {
      SCOPED_TRACE(distortion + " " + all.cameras[c].name);
      Dataset one = all;
      one.cameras = {all.cameras[c]};
      const CameraCalibrationResult r = CalibrateCameras(one, options);
      const CalibratedCamera& cal = r.cameras[0];
      ASSERT_TRUE(r.covariance_ok);
      EXPECT_EQ(cal.rejected.size(), 0u);
      std::vector<std::vector<cv::Point3f>> object;
      std::vector<std::vector<cv::Point2f>> image;
      OpenCvPoints(one, 0, &object, &image);
      const cv::Size size(752, 480);
      std::vector<double> cv_f, cv_k;
      if (distortion == "radtan") {
        // From a neutral start (OpenCV's own start assumes views that fill the image and fails on
        // these): focal length half the image width, principal point at the centre, no distortion.
        cv::Mat K = (cv::Mat_<double>(3, 3) << 376, 0, 376, 0, 376, 240, 0, 0, 1), D = cv::Mat::zeros(5, 1, CV_64F);
        std::vector<cv::Mat> rv, tv;
        cv::calibrateCamera(object, image, size, K, D, rv, tv, cv::CALIB_FIX_K3 | cv::CALIB_USE_INTRINSIC_GUESS,
                            cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 500, 1e-15));
        cv_f = {K.at<double>(0, 0), K.at<double>(1, 1), K.at<double>(0, 2), K.at<double>(1, 2)};
        cv_k = {D.at<double>(0), D.at<double>(1), D.at<double>(2), D.at<double>(3)};
      } else {
        std::vector<std::vector<cv::Point3d>> o3;
        std::vector<std::vector<cv::Point2d>> i2;
        for (size_t v = 0; v < object.size(); ++v) {
          o3.emplace_back(object[v].begin(), object[v].end());
          i2.emplace_back(image[v].begin(), image[v].end());
        }
        // OpenCV's fisheye calibration starts from our estimate (its own start needs views that
        // fill the image): it then says where its own optimum of the same cost lies.
        cv::Matx33d K(cal.model->intrinsics()[0], 0, cal.model->intrinsics()[2], 0, cal.model->intrinsics()[1],
                      cal.model->intrinsics()[3], 0, 0, 1);
        cv::Vec4d D(cal.model->distortion()[0], cal.model->distortion()[1], cal.model->distortion()[2],
                    cal.model->distortion()[3]);
        std::vector<cv::Vec3d> rv, tv;
        cv::fisheye::calibrate(o3, i2, size, K, D, rv, tv,
                               cv::fisheye::CALIB_USE_INTRINSIC_GUESS | cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC |
                                   cv::fisheye::CALIB_FIX_SKEW,
                               cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 500, 1e-15));
        cv_f = {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
        cv_k = {D[0], D[1], D[2], D[3]};
      }
      for (size_t i = 0; i < 4; ++i) {
        EXPECT_LT(std::abs(cal.model->intrinsics()[i] - cv_f[i]), 0.05 * cal.intrinsics_sigma[i])
            << "intrinsic " << i << ": vical " << cal.model->intrinsics()[i] << " +- " << cal.intrinsics_sigma[i]
            << ", OpenCV " << cv_f[i];
        EXPECT_LT(std::abs(cal.model->distortion()[i] - cv_k[i]), 0.05 * cal.distortion_sigma[i])
            << "distortion " << i << ": vical " << cal.model->distortion()[i] << " +- " << cal.distortion_sigma[i]
            << ", OpenCV " << cv_k[i];
      }
    }
  }
}

TEST_F(EurocCamApril, StereoAgainstEurocsPublishedCalibrationAndTheDistortionModelsResiduals) {
  const Dataset d = Load();
  const CameraCalibrationResult r = CalibrateCameras(d, {});
  ASSERT_TRUE(r.covariance_ok);
  // reference.yaml: EuRoC's published intrinsics (Kalibr, a longer recording) and cam1 <- cam0.
  const std::vector<std::vector<double>> ref_f = {{458.654, 457.296, 367.215, 248.375}, {457.587, 456.134, 379.999, 255.238}};
  const std::vector<std::vector<double>> ref_k = {{-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05},
                                                  {-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05}};
  Eigen::Matrix4d M;
  M << 0.9999972565, 0.0023120672, 0.0003760081, -0.1100738081, -0.0023171357, 0.9998980485, 0.0140898358,
      0.0003991215, -0.0003433931, -0.0140906685, 0.9999006626, -0.0008537025, 0, 0, 0, 1;
  const Pose ref = Pose::FromMatrix(M);
  std::printf("euroc-cam-april, radtan, against reference.yaml (difference in this estimate's sigmas):\n");
  for (size_t c = 0; c < 2; ++c) {
    const CalibratedCamera& cal = r.cameras[c];
    std::printf("  %s rms %.3f px (u %.3f, v %.3f), %zu of %d corners rejected\n", cal.name.c_str(), cal.rms_px,
                cal.rms_u_px, cal.rms_v_px, cal.rejected.size(), cal.corners_used + int(cal.rejected.size()));
    for (size_t i = 0; i < 4; ++i)
      std::printf("    intrinsic %zu: %.3f +- %.3f, reference %.3f: %+.1f sigma\n", i, cal.model->intrinsics()[i],
                  cal.intrinsics_sigma[i], ref_f[c][i], (cal.model->intrinsics()[i] - ref_f[c][i]) / cal.intrinsics_sigma[i]);
    for (size_t i = 0; i < 4; ++i)
      std::printf("    distortion %zu: %.5f +- %.5f, reference %.5f: %+.1f sigma\n", i, cal.model->distortion()[i],
                  cal.distortion_sigma[i], ref_k[c][i], (cal.model->distortion()[i] - ref_k[c][i]) / cal.distortion_sigma[i]);
  }
  const CalibratedCamera& c1 = r.cameras[1];
  const Eigen::Vector3d dr = LogSO3(c1.T_cn_cnm1->R * ref.R.transpose()), dt = c1.T_cn_cnm1->t - ref.t;
  for (int i = 0; i < 3; ++i)
    std::printf("  T_c1_c0 rotation %d: %+.4f deg (%+.1f sigma), translation %d: %+.2f mm (%+.1f sigma)\n", i,
                dr[i] * 180 / M_PI, dr[i] / std::sqrt(c1.covariance_T_cn_cnm1(i, i)), i, 1e3 * dt[i],
                dt[i] / std::sqrt(c1.covariance_T_cn_cnm1(3 + i, 3 + i)));
  std::printf("  baseline %.3f mm (reference %.3f mm)\n", 1e3 * c1.T_cn_cnm1->t.norm(), 1e3 * ref.t.norm());
  // Published estimates of this rig's extrinsics disagree by 3-8 mm and 0.2-0.35 deg (the data's
  // README): the bounds of the camera-IMU test, 1 cm and 0.5 deg.
  EXPECT_LT(dt.norm(), 0.01);
  EXPECT_LT(dr.norm() * 180 / M_PI, 0.5);
  for (size_t c = 0; c < 2; ++c) EXPECT_NEAR(r.cameras[c].model->intrinsics()[0], ref_f[c][0], 0.05 * ref_f[c][0]);

  // The diagnosis: with radtan the corners near the image's edges are rejected far more often than
  // the others, and the calibration says so; the equidistant model fits the same corners at the
  // edges as inside, and rejects almost none.
  for (const auto& cal : r.cameras) {
    ASSERT_FALSE(cal.hints.empty()) << cal.name;
    EXPECT_NE(cal.hints[0].find("near the image's edges"), std::string::npos) << cal.hints[0];
  }
  const CameraCalibrationResult e = CalibrateCameras(Load("equidistant"), {});
  for (size_t c = 0; c < 2; ++c) {
    const CalibratedCamera& cal = e.cameras[c];
    std::printf("  equidistant %s: rms %.3f px, edges %.3f px, inside %.3f px, %zu rejected\n", cal.name.c_str(),
                cal.rms_px, cal.edge_rms_px, cal.interior_rms_px, cal.rejected.size());
    EXPECT_TRUE(cal.hints.empty()) << cal.hints.front();
    EXPECT_LT(cal.edge_rms_px, 1.5 * cal.interior_rms_px);
    EXPECT_LT(cal.rms_px, r.cameras[c].rms_px);
  }
}

}  // namespace
}  // namespace vical

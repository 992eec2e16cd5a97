// Built-in plugins: camera models, targets, the ASL data source (including bad input), registry.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/ccalib/omnidir.hpp>
#include <fstream>
#include <random>
#include <set>

#include "core/data/clock_runs.h"
#include "core/pipeline/model_space.h"
#include "core/pipeline/registry.h"
#include "core/util/error.h"
#include "plugins/camera_models/central/central_camera.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/data_sources/asl/asl_data_source.h"
#include "plugins/register_builtins.h"
#include "plugins/targets/grid_targets.h"
#include "tests/support/temp_dir.h"
#include "tests/support/thermometer_sensor.h"

namespace vical {
namespace {

using ::testing::HasSubstr;

TEST(PinholeCamera, ProjectUnprojectRoundTripAndJacobian) {
  for (const std::string dist : {"radtan", "equidistant", "none"}) {
    const std::vector<double> coeffs = dist == "radtan" ? std::vector<double>{-0.28, 0.07, 2e-4, 2e-5}
                                       : dist == "none" ? std::vector<double>{}
                                                        : std::vector<double>{0.02, -0.01, 0.003, -0.001};
    PinholeCamera cam({458.6, 457.3, 367.2, 248.4}, dist, coeffs, 752, 480);
    for (const Eigen::Vector3d p : {Eigen::Vector3d(0.1, -0.2, 1.0), Eigen::Vector3d(-0.3, 0.25, 0.9)}) {
      Eigen::Vector2d uv;
      Eigen::Matrix<double, 2, 3> J;
      ASSERT_TRUE(cam.Project(p, &uv, &J));
      Eigen::Vector3d ray;
      ASSERT_TRUE(cam.Unproject(uv, &ray));
      EXPECT_LE((ray - p / p.z()).norm(), 1e-9) << dist;
      const double h = 1e-7;
      for (int i = 0; i < 3; ++i) {
        Eigen::Vector2d up, um;
        cam.Project(p + h * Eigen::Vector3d::Unit(i), &up);
        cam.Project(p - h * Eigen::Vector3d::Unit(i), &um);
        EXPECT_LE((J.col(i) - (up - um) / (2 * h)).norm(), 1e-4) << dist;
      }
    }
    Eigen::Vector2d uv;
    EXPECT_FALSE(cam.Project({0.1, 0.1, -1.0}, &uv)) << "behind the camera";
  }
}

// Every camera model Kalibr users have, with parameters of a real lens of its kind (fisheye ones
// near Usenko et al.'s 2018 values for the EuRoC / TUM-VI cameras).
std::vector<CameraModelPtr> EveryCameraModel() {
  return {
      std::make_shared<PinholeCamera>(std::vector<double>{458.6, 457.3, 367.2, 248.4}, "radtan",
                                      std::vector<double>{-0.28, 0.07, 2e-4, 2e-5}, 752, 480),
      std::make_shared<PinholeCamera>(std::vector<double>{190.0, 190.0, 254.9, 256.9}, "equidistant",
                                      std::vector<double>{0.0034, 0.0007, -0.0021, 0.0002}, 512, 512),
      std::make_shared<PinholeCamera>(std::vector<double>{280.0, 281.0, 252.0, 255.0}, "fov", std::vector<double>{0.92},
                                      512, 512),
      std::make_shared<CentralCamera>("omni", std::vector<double>{0.9, 480.0, 481.0, 255.0, 254.0}, "radtan",
                                      std::vector<double>{-0.05, 0.02, 1e-4, -2e-4}, 512, 512),
      std::make_shared<CentralCamera>("omni", std::vector<double>{1.4, 600.0, 600.0, 255.0, 254.0}, "none",
                                      std::vector<double>{}, 512, 512),
      std::make_shared<CentralCamera>("ds", std::vector<double>{-0.18, 0.59, 157.0, 157.0, 254.9, 256.9}, "none",
                                      std::vector<double>{}, 512, 512),
      std::make_shared<CentralCamera>("ds", std::vector<double>{0.2, 0.4, 300.0, 301.0, 254.9, 256.9}, "none",
                                      std::vector<double>{}, 512, 512),
      std::make_shared<CentralCamera>("eucm", std::vector<double>{0.63, 1.04, 191.0, 191.0, 254.9, 256.9}, "none",
                                      std::vector<double>{}, 512, 512),
      std::make_shared<CentralCamera>("eucm", std::vector<double>{0.3, 1.2, 300.0, 300.0, 254.9, 256.9}, "none",
                                      std::vector<double>{}, 512, 512),
  };
}

// Directions from the optical axis out to `max_deg`, all around it.
std::vector<Eigen::Vector3d> Directions(double max_deg) {
  std::vector<Eigen::Vector3d> out;
  for (double deg = 0; deg <= max_deg; deg += 2.5)
    for (double az = 0.1; az < 6.28; az += 0.7) {
      const double t = deg * M_PI / 180;
      out.emplace_back(std::sin(t) * std::cos(az), std::sin(t) * std::sin(az), std::cos(t));
    }
  return out;
}

TEST(CameraModels, ProjectionAndUnprojectionRoundTripOutToTheEdgeOfTheFieldOfView) {
  for (const CameraModelPtr& cam : EveryCameraModel()) {
    int projected = 0;
    for (const Eigen::Vector3d& d : Directions(89.0)) {
      for (double range : {0.3, 2.0}) {
        const Eigen::Vector3d p = range * d;
        Eigen::Vector2d uv;
        if (!cam->Project(p, &uv)) continue;  // outside this model's field of view: fine
        // Out to the edge of the image and half its size beyond (a pinhole model at 85 degrees
        // lands 10^4 image widths away, where no undistortion is asked for).
        if (uv.x() < -0.5 * cam->width() || uv.x() > 1.5 * cam->width() || uv.y() < -0.5 * cam->height() ||
            uv.y() > 1.5 * cam->height())
          continue;
        ++projected;
        Eigen::Vector3d ray;
        ASSERT_TRUE(cam->Unproject(uv, &ray)) << cam->name() << " at " << p.transpose();
        // The same direction: the undistortion converges to 1e-12 in normalised coordinates. (The
        // angle by atan2 of the cross and dot products: acos resolves no finer than 1.5e-8 near 1.)
        const double angle = std::atan2(ray.normalized().cross(d).norm(), ray.normalized().dot(d));
        EXPECT_LT(angle, 1e-8) << cam->name() << " at " << p.transpose();
      }
    }
    EXPECT_GT(projected, 100) << cam->name();
    // Behind the image plane a point either does not project or, where the model's field of view
    // reaches that far, has no z = 1 ray to unproject to; straight behind, nothing projects.
    int beyond_90 = 0;
    for (const Eigen::Vector3d& d : Directions(60.0)) {
      Eigen::Vector2d uv;
      const Eigen::Vector3d behind(d.x(), d.y(), -d.z() - 0.05);
      if (cam->Project(behind, &uv)) {
        ++beyond_90;
        Eigen::Vector3d ray;
        EXPECT_FALSE(cam->Unproject(uv, &ray)) << cam->name() << " at " << behind.transpose();
      }
    }
    Eigen::Vector2d uv;
    EXPECT_FALSE(cam->Project({0.0, 0.0, -1.0}, &uv)) << cam->name() << ": straight behind";
    if (cam->projection_name() == "pinhole") EXPECT_EQ(beyond_90, 0) << cam->name();
  }
}

TEST(CameraModels, JacobiansMatchCentralDifferences) {
  for (const CameraModelPtr& cam : EveryCameraModel()) {
    const std::vector<double> f = cam->intrinsics(), k = cam->distortion();
    const int nf = static_cast<int>(f.size()), n = static_cast<int>(f.size() + k.size());
    for (const Eigen::Vector3d& d : Directions(70.0)) {
      const Eigen::Vector3d p = 1.3 * d;
      Eigen::Vector2d uv, uv2;
      Eigen::Matrix<double, 2, 3> J, J2;
      if (!cam->Project(p, &uv, &J)) continue;
      std::vector<double> J_params(2 * n);
      ASSERT_TRUE(cam->ProjectWithParameters(p, f.data(), k.data(), &uv2, &J2, J_params.data()));
      EXPECT_LE((uv2 - uv).norm(), 1e-12) << cam->name();
      EXPECT_LE((J2 - J).norm(), 1e-9) << cam->name();
      // Central differences err by the truncation h^2 |d3 uv| / 6 and the rounding 1e-16 |uv| / h:
      // with h = 1e-6 m both stay below 1e-6 of the Jacobian's scale.
      const double h = 1e-6;
      for (int i = 0; i < 3; ++i) {
        Eigen::Vector2d up, um;
        if (!cam->Project(p + h * Eigen::Vector3d::Unit(i), &up) || !cam->Project(p - h * Eigen::Vector3d::Unit(i), &um))
          continue;
        EXPECT_LE((J.col(i) - (up - um) / (2 * h)).norm(), 1e-6 * (1 + J.norm())) << cam->name() << " d/dp" << i;
      }
      for (int c = 0; c < n; ++c) {
        std::vector<double> fp = f, fm = f, kp = k, km = k;
        const double value = c < nf ? f[c] : k[c - nf];
        const double hc = 1e-7 * std::max(1.0, std::abs(value));
        if (c < nf) fp[c] += hc, fm[c] -= hc;
        else kp[c - nf] += hc, km[c - nf] -= hc;
        Eigen::Vector2d up, um;
        if (!cam->ProjectWithParameters(p, fp.data(), kp.data(), &up) ||
            !cam->ProjectWithParameters(p, fm.data(), km.data(), &um))
          continue;
        const Eigen::Vector2d numeric = (up - um) / (2 * hc), analytic(J_params[c], J_params[n + c]);
        EXPECT_LE((analytic - numeric).norm(), 1e-5 * (1 + analytic.norm())) << cam->name() << " parameter " << c;
      }
    }
  }
}

// An independent second path for the wide-angle models: OpenCV's omnidir module (opencv_contrib's
// ccalib, its own implementation of Mei's model with radtan distortion) projects the same points
// to the same pixels; and the unified family's identities hold between vical's three code paths:
// the double sphere with xi = 0 is the extended unified model with beta = 1, which is Mei's model
// with xi = alpha / (1 - alpha) and focal lengths f / (1 - alpha). The FOV distortion against its
// closed form inverse, r = tan(w r_d) / (2 tan(w / 2)).
TEST(CameraModels, OmniAgreesWithOpenCvsOmnidirAndTheUnifiedFamilyWithItself) {
  const double xi = 0.9, fu = 480.0, fv = 481.0, pu = 255.0, pv = 254.0;
  const std::vector<double> k = {-0.05, 0.02, 1e-4, -2e-4};
  const CentralCamera omni("omni", {xi, fu, fv, pu, pv}, "radtan", k, 512, 512);
  std::vector<cv::Point3d> points;
  for (const Eigen::Vector3d& d : Directions(80.0)) points.emplace_back(1.7 * d.x(), 1.7 * d.y(), 1.7 * d.z());
  std::vector<cv::Point2d> theirs;
  const cv::Matx33d K(fu, 0, pu, 0, fv, pv, 0, 0, 1);
  cv::omnidir::projectPoints(points, theirs, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, xi, cv::Vec4d(k[0], k[1], k[2], k[3]));
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(omni.Project({points[i].x, points[i].y, points[i].z}, &uv));
    EXPECT_LE((uv - Eigen::Vector2d(theirs[i].x, theirs[i].y)).norm(), 1e-9 * (1 + uv.norm())) << i;
  }
  const double alpha = 0.63, f = 191.0;
  const CentralCamera ds("ds", {0.0, alpha, f, f, pu, pv}, "none", {}, 512, 512);
  const CentralCamera eucm("eucm", {alpha, 1.0, f, f, pu, pv}, "none", {}, 512, 512);
  const CentralCamera ucm("omni", {alpha / (1 - alpha), f / (1 - alpha), f / (1 - alpha), pu, pv}, "none", {}, 512, 512);
  int compared = 0;
  for (const Eigen::Vector3d& d : Directions(89.0)) {
    Eigen::Vector2d a, b, c;
    const bool pa = ds.Project(d, &a), pb = eucm.Project(d, &b), pc = ucm.Project(d, &c);
    EXPECT_EQ(pa, pb);
    EXPECT_EQ(pb, pc);
    if (!pa || !pb || !pc) continue;
    ++compared;
    EXPECT_LE((a - b).norm(), 1e-9);
    EXPECT_LE((b - c).norm(), 1e-9);
  }
  EXPECT_GT(compared, 200);
  const double w = 0.92;
  const PinholeCamera fov({280.0, 281.0, 252.0, 255.0}, "fov", {w}, 512, 512);
  for (const Eigen::Vector2d uv : {Eigen::Vector2d(10, 20), Eigen::Vector2d(400, 300), Eigen::Vector2d(252.5, 255)}) {
    Eigen::Vector3d ray;
    ASSERT_TRUE(fov.Unproject(uv, &ray));
    const Eigen::Vector2d m((uv.x() - 252.0) / 280.0, (uv.y() - 255.0) / 281.0);
    const double rd = m.norm(), r = std::tan(w * rd) / (2 * std::tan(w / 2));
    EXPECT_LE((ray.head<2>() - m * (r / rd)).norm(), 1e-10);
  }
}

TEST(CameraModels, KalibrNamesCreateThemAndBadValuesAreNamed) {
  PluginRegistry r;
  RegisterBuiltinPlugins(&r);
  for (const CameraModelPtr& cam : EveryCameraModel()) {
    KalibrCamera kc;
    kc.camera_model = cam->projection_name();
    kc.distortion_model = cam->distortion_name();
    kc.intrinsics = cam->intrinsics();
    kc.distortion_coeffs = cam->distortion();
    kc.width = cam->width();
    kc.height = cam->height();
    const CameraModelPtr made = r.CreateCameraModel(kc);
    EXPECT_EQ(made->name(), cam->name());
    Eigen::Vector2d a, b;
    ASSERT_TRUE(made->Project({0.1, 0.2, 1.0}, &a));
    ASSERT_TRUE(cam->WithParameters(cam->intrinsics(), cam->distortion())->Project({0.1, 0.2, 1.0}, &b));
    EXPECT_EQ(a, b);
  }
  auto message = [](auto&& make) {
    try {
      make();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_THAT(message([] { CentralCamera("ds", {0.1, 0.5, 1, 1, 0}, "none", {}, 10, 10); }),
              HasSubstr("needs 6 values [xi, alpha, fu, fv, pu, pv], got 5"));
  EXPECT_THAT(message([] { CentralCamera("eucm", {0.5, 1, 1, 1, 0, 0}, "radtan", {0, 0, 0, 0}, 10, 10); }),
              HasSubstr("unknown distortion_model 'radtan' (known: none)"));
  EXPECT_THAT(message([] { CentralCamera("ds", {0.1, 1.5, 1, 1, 0, 0}, "none", {}, 10, 10); }),
              HasSubstr("alpha must lie in (0, 1)"));
  EXPECT_THAT(message([] { PinholeCamera({1, 1, 0, 0}, "fov", {}, 10, 10); }), HasSubstr("needs 1 distortion_coeffs, got 0"));
}

TEST(PinholeCamera, RejectsWrongCoefficientCounts) {
  try {
    PinholeCamera cam({1, 1, 0, 0}, "radtan", {0.1, 0.2}, 10, 10);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("needs 4 distortion_coeffs, got 2"));
  }
}

TEST(AprilGridTarget, PointIdsFollowKalibrLayout) {
  const AprilGridTarget t(6, 6, 0.088, 0.3);
  EXPECT_EQ(t.num_points(), 144);
  EXPECT_EQ(t.point_cols(), 12);
  // id = r*12 + c; x = floor(c/2)*s*(1+spacing) + (c mod 2)*s.
  EXPECT_LE((t.Point(0) - Eigen::Vector3d(0, 0, 0)).norm(), 1e-15);
  EXPECT_LE((t.Point(1) - Eigen::Vector3d(0.088, 0, 0)).norm(), 1e-15);
  EXPECT_LE((t.Point(2) - Eigen::Vector3d(0.088 * 1.3, 0, 0)).norm(), 1e-15);
  EXPECT_LE((t.Point(12 * 3 + 5) - Eigen::Vector3d(2 * 0.088 * 1.3 + 0.088, 0.088 * 1.3 + 0.088, 0)).norm(), 1e-15);
  // Tag 7 (row 1, col 1) owns rows 2-3 and columns 2-3.
  const auto c = t.TagCorners(7);
  EXPECT_EQ(c[0], 2 * 12 + 2);
  EXPECT_EQ(c[2], 3 * 12 + 3);
}

TEST(CheckerboardTarget, PointIds) {
  const CheckerboardTarget t(6, 7, 0.02, 0.03);
  EXPECT_EQ(t.num_points(), 42);
  EXPECT_LE((t.Point(7 * 2 + 3) - Eigen::Vector3d(3 * 0.03, 2 * 0.02, 0)).norm(), 1e-15);
}

// DarkRegions is the pattern Reflectance draws: at 200,000 random points over and around each board
// (off the rectangles' edges by more than 1e-9 m) a point is black exactly where one rectangle holds
// it, and no two rectangles overlap.
TEST(Targets, DarkRegionsAreThePrintedPattern) {
  const AprilGridTarget grid(6, 6, 0.088, 0.3);
  const CheckerboardTarget board(6, 7, 0.02, 0.03);
  std::mt19937 rng(5);
  for (const Target* t : {static_cast<const Target*>(&grid), static_cast<const Target*>(&board)}) {
    const auto rects = t->DarkRegions();
    ASSERT_FALSE(rects.empty()) << t->name();
    double x_max = 0, y_max = 0;
    for (const auto& r : rects) x_max = std::max(x_max, r.x1), y_max = std::max(y_max, r.y1);
    std::uniform_real_distribution<double> ux(-0.1, x_max + 0.1), uy(-0.1, y_max + 0.1);
    int black = 0;
    for (int k = 0; k < 200000; ++k) {
      const double x = ux(rng), y = uy(rng);
      int inside = 0;
      bool near_edge = false;
      for (const auto& r : rects) {
        const double d = std::min({std::abs(x - r.x0), std::abs(x - r.x1), std::abs(y - r.y0), std::abs(y - r.y1)});
        if (d < 1e-9) near_edge = true;
        inside += x > r.x0 && x < r.x1 && y > r.y0 && y < r.y1;
      }
      if (near_edge) continue;
      ASSERT_LE(inside, 1) << t->name() << " at " << x << ", " << y;
      ASSERT_EQ(t->Reflectance(x, y), inside ? 0.0 : 1.0) << t->name() << " at " << x << ", " << y;
      black += inside;
    }
    EXPECT_GT(black, 20000) << t->name();  // the test saw the pattern, not only the margin
  }
}

// The direct error's exposure time at t_e = 0 has a zero score (the blur grows with t_e^2):
// discovery leaves it out of its candidates, saying why; from a nominal exposure it is testable.
// The corner error's effects are all testable.
TEST(PluginRegistry, ExposureTimeIsScoreTestableOnlyFromANominalExposure) {
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  Profile p;
  p.model.camera_error = "direct";
  std::vector<std::string> why;
  std::set<std::string> testable = ScoreTestableCameraEffects(registry, p, &why);
  EXPECT_FALSE(testable.count("exposure-time"));
  EXPECT_TRUE(testable.count("vignetting") && testable.count("psf") && testable.count("time-drift"));
  ASSERT_EQ(why.size(), 1u);
  EXPECT_THAT(why[0], HasSubstr("exposure-time: at its neutral value t_e = 0 the score is zero"));
  EXPECT_THAT(why[0], HasSubstr("direct.exposure_time_s"));
  p.estimation.camera.direct.exposure_time_s = 0.003;
  why.clear();
  testable = ScoreTestableCameraEffects(registry, p, &why);
  EXPECT_TRUE(testable.count("exposure-time"));
  EXPECT_TRUE(why.empty());
  p.model.camera_error = "corner";
  const auto all = registry.CreateCameraError("corner")->effects();
  EXPECT_EQ(ScoreTestableCameraEffects(registry, p), std::set<std::string>(all.begin(), all.end()));
}

TEST(PluginRegistry, UnknownNamesListTheKnownOnes) {
  PluginRegistry r;
  RegisterBuiltinPlugins(&r);
  try {
    r.CreateImuModel("sise-effect");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("unknown imu model 'sise-effect' (known: basic"));
  }
  KalibrCamera kc;
  kc.camera_model = "omni";
  kc.distortion_model = "equidistant";
  try {
    r.CreateCameraModel(kc);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("unknown camera model 'omni-equidistant' (known: pinhole-radtan, pinhole-equidistant"));
    EXPECT_THAT(e.what(), HasSubstr("omni-radtan"));
  }
  EXPECT_THROW(r.AddImuModel("basic", "again", [] { return nullptr; }), Error);
}

// --- ASL data source and bad input ---

class AslTest : public ::testing::Test {
 protected:
  void SetUp() override {
    registry_.reset(new PluginRegistry());
    RegisterBuiltinPlugins(registry_.get());
    Write("camchain.yaml",
          "cam0:\n  camera_model: pinhole\n  intrinsics: [458.654, 457.296, 367.215, 248.375]\n"
          "  distortion_model: radtan\n  distortion_coeffs: [-0.28, 0.07, 0.0002, 0.00002]\n"
          "  resolution: [752, 480]\n");
    Write("imu.yaml",
          "update_rate: 200.0\naccelerometer_noise_density: 2.0e-03\naccelerometer_random_walk: 3.0e-03\n"
          "gyroscope_noise_density: 1.6968e-04\ngyroscope_random_walk: 1.9393e-05\n");
    Write("target.yaml", "target_type: 'aprilgrid'\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n");
    Write("mav0/imu0/data.csv", "#timestamp,wx,wy,wz,ax,ay,az\n1000,0.1,0.2,0.3,9.8,0,0\n6000,0.1,0.2,0.3,9.8,0,0\n");
    Write("mav0/cam0/data.csv", "#timestamp,filename\n1000,1000.png\n2000,2000.png\n");
    Write("mav0/cam0/corners.csv", "#timestamp,id,u,v\n1000,0,10.5,20.5\n1000,1,11.5,20.5\n2000,5,12,13\n");
  }
  void Write(const std::string& rel, const std::string& text) {
    const auto p = dir_.path() / rel;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p) << text;
  }
  std::string Path(const std::string& rel) const { return (dir_.path() / rel).string(); }
  DataSourceRequest Request() const {
    DataSourceRequest r;
    r.path = dir_.path().string();
    return r;
  }
  // Loads and returns the error message ("" if it loaded).
  std::string LoadError() {
    try {
      AslDataSource(registry_.get()).Load(Request());
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  testing::TempDir dir_;
  std::unique_ptr<PluginRegistry> registry_;
};

TEST_F(AslTest, LoadsAWellFormedFolder) {
  const Dataset d = AslDataSource(registry_.get()).Load(Request());
  ASSERT_EQ(d.imu.samples.size(), 2u);
  EXPECT_EQ(d.imu.samples[1].t_ns, 6000);
  EXPECT_DOUBLE_EQ(d.imu.noise.gyroscope_noise_density, 1.6968e-04);
  ASSERT_EQ(d.cameras.size(), 1u);
  ASSERT_EQ(d.cameras[0].frames.size(), 2u);
  EXPECT_EQ(d.cameras[0].frames[0].corners.size(), 2u);
  EXPECT_EQ(d.cameras[0].frames[1].corners[0].point_id, 5);
  EXPECT_EQ(d.cameras[0].model->name(), "pinhole-radtan");
}

TEST_F(AslTest, ReadsTheStreamsOfRegisteredSensorsAndNamesTheirProblems) {
  testing::AddThermometer(registry_.get());
  Write("mav0/temp0/sensor.yaml", "sensor_type: thermometer\nnoise_density: 0.1\nR: [[1, 0], [0, 1]]\n");
  Write("mav0/temp0/data.csv", "#timestamp [ns],T [degC]\n1000,20.5\n3000,20.7\n");
  // EuRoC's own sensor.yaml files are no plugin's and are passed over quietly.
  Write("mav0/leica0/sensor.yaml", "sensor_type: position\n");
  std::vector<std::string> warnings;
  DataSourceRequest req = Request();
  req.warn = [&](const std::string& w) { warnings.push_back(w); };
  Dataset d = AslDataSource(registry_.get()).Load(req);
  ASSERT_EQ(d.sensors.size(), 1u);
  EXPECT_EQ(d.sensors[0].name, "temp0");
  EXPECT_EQ(d.sensors[0].type, "thermometer");
  EXPECT_EQ(d.sensors[0].fields, std::vector<std::string>{"T [degC]"});
  ASSERT_EQ(d.sensors[0].samples.size(), 2u);
  EXPECT_EQ(d.sensors[0].samples[1].t_ns, 3000);
  EXPECT_DOUBLE_EQ(d.sensors[0].samples[1].values[0], 20.7);
  EXPECT_EQ(d.sensors[0].config.Numbers("R", 4), (std::vector<double>{1, 0, 0, 1}));  // a matrix, row by row
  EXPECT_TRUE(warnings.empty());
  // A type no plugin registers: a warning naming the file, the line and the sensors known.
  Write("mav0/baro0/sensor.yaml", "# a barometer\nsensor_type: barometer\n");
  d = AslDataSource(registry_.get()).Load(req);
  EXPECT_EQ(d.sensors.size(), 1u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_THAT(warnings[0], HasSubstr(Path("mav0/baro0/sensor.yaml") + ":2: sensor_type 'barometer' is no registered sensor (known: thermometer)"));
  std::filesystem::remove_all(dir_.path() / "mav0/baro0");
  // Stamps out of order, a short row, a missing key, a folder not named for the sensor's prefix.
  Write("mav0/temp0/data.csv", "#t\n1000,20.5\n900,20.7\n");
  EXPECT_THAT(LoadError(), HasSubstr(Path("mav0/temp0/data.csv") + ":3: timestamp 900 ns is not after the previous sample's (line 2)"));
  Write("mav0/temp0/data.csv", "#t\n1000\n");
  EXPECT_THAT(LoadError(), HasSubstr(Path("mav0/temp0/data.csv") + ":2: expected 2 fields"));
  Write("mav0/temp0/sensor.yaml", "sensor_type: thermometer\n");
  EXPECT_THAT(LoadError(), HasSubstr(Path("mav0/temp0/sensor.yaml") + ": no key 'noise_density' (keys: sensor_type)"));
  std::filesystem::rename(dir_.path() / "mav0/temp0", dir_.path() / "mav0/thermo");
  Write("mav0/thermo/sensor.yaml", "sensor_type: thermometer\nnoise_density: 0.1\n");
  EXPECT_THAT(LoadError(), HasSubstr("a stream of sensor 'thermometer' is named temp<n> (temp0, temp1, ...), not 'thermo'"));
}

TEST_F(AslTest, TruncatedImuRowNamesFileAndLine) {
  Write("mav0/imu0/data.csv", "#header\n1000,0.1,0.2,0.3,9.8,0,0\n2000,0.1,0.2\n");
  const std::string e = LoadError();
  EXPECT_THAT(e, HasSubstr(Path("mav0/imu0/data.csv") + ":3: expected 7 fields"));
  EXPECT_THAT(e, HasSubstr("truncated"));
}

TEST_F(AslTest, NonNumericFieldNamesFileLineAndField) {
  Write("mav0/imu0/data.csv", "1000,0.1,0.2,0.3,9.8,0,0\n2000,0.1,abc,0.3,9.8,0,0\n");
  EXPECT_THAT(LoadError(), HasSubstr("data.csv:2: field 3 ('w_y') is not a number: 'abc'"));
}

TEST_F(AslTest, NanValueIsRejected) {
  Write("mav0/imu0/data.csv", "1000,0.1,0.2,0.3,9.8,0,0\n2000,0.1,0.2,0.3,nan,0,0\n");
  EXPECT_THAT(LoadError(), HasSubstr("data.csv:2: field 5 ('a_x') is not finite: 'nan'"));
}

TEST_F(AslTest, DuplicatedAndNonMonotonicTimestamps) {
  Write("mav0/imu0/data.csv", "1000,0.1,0.2,0.3,9.8,0,0\n1000,0.1,0.2,0.3,9.8,0,0\n");
  EXPECT_THAT(LoadError(), HasSubstr("data.csv:2: timestamp 1000 ns is a duplicate of the previous sample's (line 1)"));
  // Stamps that step back more often than a jumping clock does: not in time order.
  Write("mav0/imu0/data.csv", "2000,0.1,0.2,0.3,9.8,0,0\n1000,0.1,0.2,0.3,9.8,0,0\n3000,0.1,0.2,0.3,9.8,0,0\n"
                              "2500,0.1,0.2,0.3,9.8,0,0\n4000,0.1,0.2,0.3,9.8,0,0\n3500,0.1,0.2,0.3,9.8,0,0\n");
  EXPECT_THAT(LoadError(), HasSubstr("data.csv:2: timestamp 1000 ns is earlier than the previous one's, and the "
                                     "stamps step back 3 times in all"));
  // The lower-level reader without runs refuses the first step.
  EXPECT_THROW(ReadAslImuCsv(Path("mav0/imu0/data.csv")), Error);
  Write("mav0/imu0/data.csv", "1000,0.1,0.2,0.3,9.8,0,0\n2000,0.1,0.2,0.3,9.8,0,0\n");
  Write("mav0/cam0/data.csv", "1000,a.png\n1000,b.png\n");
  EXPECT_THAT(LoadError(), HasSubstr("cam0/data.csv:2: timestamp 1000 ns is a duplicate of the previous frame's"));
}

// Message streams: a step back beyond the tolerance is a jump only where the next stamps stay behind
// the old clock's latest; a single stamp far back with the old clock going on after it is a late
// message and stays in its run, as do small reorderings.
TEST(ClockRuns, AJumpIsConfirmedByTheStampsAfterIt) {
  std::vector<int64_t> jumped, late, reordered;
  for (int64_t t = 0; t <= 100; t += 10) jumped.push_back(t), late.push_back(t), reordered.push_back(t);
  for (int64_t t = 40; t <= 200; t += 10) jumped.push_back(t);  // back by 60, then on from there
  late.push_back(20);                                           // one message stamped far back
  for (int64_t t = 110; t <= 200; t += 10) late.push_back(t), reordered.push_back(t);
  std::swap(reordered[5], reordered[6]);                        // two neighbours swapped (10 apart)
  const auto j = SplitAtBackwardSteps(jumped, {}, 15, 5);
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[1].begin, 11u);
  EXPECT_EQ(j[0].last_ns, 100);
  EXPECT_EQ(j[1].first_ns, 40);
  const auto l = SplitAtBackwardSteps(late, {}, 15, 5);
  ASSERT_EQ(l.size(), 1u);
  EXPECT_EQ(l[0].first_ns, 0);
  EXPECT_EQ(l[0].last_ns, 200);
  EXPECT_EQ(SplitAtBackwardSteps(reordered, {}, 15, 5).size(), 1u);
  // Without confirmation the late message starts a run; without tolerance so does the swap.
  EXPECT_EQ(SplitAtBackwardSteps(late, {}, 15, 0).size(), 2u);
  EXPECT_EQ(SplitAtBackwardSteps(reordered, {}, 0, 0).size(), 2u);
}

// A clock that jumped back once: the IMU and the camera both step back at the same moment; the part
// that the other streams overlap most is kept (here the longer one, after the step) and the note
// names the step, the part kept and the part left out.
TEST_F(AslTest, ClockJumpKeepsOnePartOfEveryStream) {
  std::string imu = "#t\n", list = "#t\n", corners = "#t\n";
  auto add = [&](int64_t t, bool frame) {
    imu += std::to_string(t) + ",0.1,0.2,0.3,9.8,0,0\n";
    if (frame) {
      list += std::to_string(t) + "," + std::to_string(t) + ".png\n";
      corners += std::to_string(t) + ",0,10,20\n";
    }
  };
  for (int i = 0; i < 10; ++i) add(10'000 + 1000 * i, i % 2 == 0);  // 10000 .. 19000
  for (int i = 0; i < 30; ++i) add(5'000 + 1000 * i, i % 2 == 0);   // back to 5000 .. 34000
  Write("mav0/imu0/data.csv", imu);
  Write("mav0/cam0/data.csv", list);
  Write("mav0/cam0/corners.csv", corners);
  const Dataset d = AslDataSource(registry_.get()).Load(Request());
  ASSERT_EQ(d.imu.samples.size(), 30u);
  EXPECT_EQ(d.imu.samples.front().t_ns, 5000);
  ASSERT_EQ(d.cameras[0].frames.size(), 15u);
  EXPECT_EQ(d.cameras[0].frames.front().t_ns, 5000);
  ASSERT_EQ(d.notes.size(), 2u);
  EXPECT_THAT(d.notes[0], HasSubstr(Path("mav0/imu0/data.csv") + ": the timestamps step back (by 1.4e-05 s at line 12)"));
  EXPECT_THAT(d.notes[0], HasSubstr("Kept: the part from line 12, stamps 5000 to 34000 ns"));
  EXPECT_THAT(d.notes[0], HasSubstr("Not used: from line 2, stamps 10000 to 19000 ns"));
  EXPECT_THAT(d.notes[1], HasSubstr(Path("mav0/cam0/data.csv") + ": the timestamps step back"));
}

TEST_F(AslTest, CornerIdOutsideTheTarget) {
  Write("mav0/cam0/corners.csv", "1000,0,10,20\n1000,144,11,20\n");
  EXPECT_THAT(LoadError(), HasSubstr("corners.csv:2: point_id 144 is outside the target (aprilgrid 6x6 tags"));
}

TEST_F(AslTest, CornerAtUnlistedTimestampOrTwice) {
  Write("mav0/cam0/corners.csv", "1500,0,10,20\n");
  EXPECT_THAT(LoadError(), HasSubstr("corners.csv:1: timestamp 1500 ns is not listed in"));
  Write("mav0/cam0/corners.csv", "1000,3,10,20\n1000,3,11,20\n");
  EXPECT_THAT(LoadError(), HasSubstr("corners.csv:2: point_id 3 appears twice"));
}

TEST_F(AslTest, MissingYamlKeyNamesFileLineAndPresentKeys) {
  Write("imu.yaml", "update_rate: 200.0\naccelerometer_noise_density: 2.0e-03\n"
                    "gyroscope_noise_density: 1.6968e-04\ngyroscope_random_walk: 1.9393e-05\n");
  const std::string e = LoadError();
  EXPECT_THAT(e, HasSubstr(Path("imu.yaml") + ":1: imu.yaml is missing key 'accelerometer_random_walk'"));
  EXPECT_THAT(e, HasSubstr("present keys: update_rate, accelerometer_noise_density"));
  SetUp();  // a valid folder again
  Write("camchain.yaml", "cam0:\n  camera_model: pinhole\n  distortion_model: radtan\n");
  EXPECT_THAT(LoadError(), HasSubstr("camera 'cam0' is missing key 'intrinsics'"));
}

TEST_F(AslTest, MissingFilesAreNamed) {
  std::filesystem::remove(dir_.path() / "mav0/cam0/corners.csv");
  EXPECT_THAT(LoadError(), HasSubstr("corners.csv: not found"));
  std::filesystem::remove(dir_.path() / "target.yaml");
  EXPECT_THAT(LoadError(), HasSubstr("target.yaml: cannot open file"));
}

TEST_F(AslTest, UnknownTargetTypeListsKnownTargets) {
  Write("target.yaml", "target_type: 'circlegrid'\ntargetRows: 5\n");
  EXPECT_THAT(LoadError(), HasSubstr("unknown target 'circlegrid' (known: checkerboard, aprilgrid)"));
}

}  // namespace
}  // namespace vical

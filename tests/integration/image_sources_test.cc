// Image data sources end to end on a rendered simulated recording: the detection cache, the ROS1 bag
// round trip (every image encoding), Kalibr's bagcreater folder, time windows, target YAMLs that do
// not match the board, bad bags, and the coverage report.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <map>

#include "core/diagnostics/coverage.h"
#include "core/io/asl_writer.h"
#include "core/io/kalibr_yaml.h"
#include "core/pipeline/camera_calibration.h"
#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "core/util/error.h"
#include "core/util/time.h"
#include "plugins/register_builtins.h"
#include "tests/support/bag_rewrite.h"
#include "tests/support/temp_dir.h"
#ifdef VICAL_HAVE_ROSBAG
#include "plugins/data_sources/rosbag/rosbag_data_source.h"
#endif
#include "plugins/data_sources/asl/asl_data_source.h"

namespace vical {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kProfiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";

// One rendered recording (8 s of the 2013 paper's scenario, 161 images) shared by the tests.
class ImageSourcesTest : public ::testing::Test {
 protected:
  // Rendered once per process (both suites use it); removed at exit.
  static void SetUpTestSuite() {
    if (dir_) return;
    RegisterBuiltinPlugins(&registry_);
    scenario_ = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
    scenario_.duration_s = 8;
    scenario_.render_images = true;
    static testing::TempDir dir;
    dir_ = &dir;
    const Dataset d = Simulate(scenario_, registry_, 0, &truth_);
    WriteSimulation(scenario_, d, truth_, asl().string());
  }
  static fs::path asl() { return dir_->path() / "asl"; }
  static fs::path scratch(const std::string& name) { return dir_->path() / name; }

  struct Loaded {
    Dataset dataset;
    std::vector<std::string> warnings;
    std::string all() const {
      std::string s;
      for (const auto& w : warnings) s += w + "\n";
      return s;
    }
  };
  static Loaded Load(const Profile& p, const std::string& output_dir = "", bool cameras_only = false) {
    Loaded l;
    LoadOptions o;
    o.output_dir = output_dir;
    o.cameras_only = cameras_only;
    l.dataset = LoadDataset(p, registry_, {nullptr, [&](const std::string& w) { l.warnings.push_back(w); }}, o);
    return l;
  }
  static Profile ProfileFor(const fs::path& data, const std::string& source = "asl") {
    Profile p;
    p.data.path = data.string();
    p.data.source = source;
    return p;
  }
  static void ExpectSameFrames(const std::vector<CameraFrame>& a, const std::vector<CameraFrame>& b, double tol_px) {
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].t_ns, b[i].t_ns) << i;
      ASSERT_EQ(a[i].corners.size(), b[i].corners.size()) << "frame " << i;
      for (size_t k = 0; k < a[i].corners.size(); ++k) {
        ASSERT_EQ(a[i].corners[k].point_id, b[i].corners[k].point_id) << "frame " << i;
        if (tol_px == 0) {
          ASSERT_EQ(a[i].corners[k].uv, b[i].corners[k].uv) << "frame " << i;
        } else {
          ASSERT_LE((a[i].corners[k].uv - b[i].corners[k].uv).norm(), tol_px) << "frame " << i;
        }
      }
    }
  }

  static PluginRegistry registry_;
  static Scenario scenario_;
  static SimulationTruth truth_;
  static testing::TempDir* dir_;
};
PluginRegistry ImageSourcesTest::registry_;  // NOLINT: shared by the suites
Scenario ImageSourcesTest::scenario_;
SimulationTruth ImageSourcesTest::truth_;
testing::TempDir* ImageSourcesTest::dir_ = nullptr;

// A second run reads the detections cached next to the first run's output instead of detecting; a
// changed target YAML invalidates the cache.
TEST_F(ImageSourcesTest, DetectionsAreCachedNextToTheOutput) {
  const fs::path out = scratch("cache-run");
  const Loaded first = Load(ProfileFor(asl()), out.string());
  const auto& s1 = first.dataset.cameras.at(0).detection;
  ASSERT_TRUE(s1.has_value());
  EXPECT_FALSE(s1->from_cache);
  EXPECT_EQ(s1->images, static_cast<int>(first.dataset.cameras[0].frames.size()));
  EXPECT_GT(s1->with_target, s1->images * 9 / 10);
  EXPECT_TRUE(fs::exists(out / "detections" / "cam0" / "corners.csv"));
  EXPECT_TRUE(fs::exists(out / "detections" / "cam0" / "detection.yaml"));

  const Loaded second = Load(ProfileFor(asl()), out.string());
  const auto& s2 = second.dataset.cameras.at(0).detection;
  ASSERT_TRUE(s2.has_value());
  EXPECT_TRUE(s2->from_cache);
  EXPECT_EQ(s2->with_target, s1->with_target);
  ExpectSameFrames(first.dataset.cameras[0].frames, second.dataset.cameras[0].frames, 0.0);

  // Another target description (after editing target.yaml): the cache is not trusted.
  const fs::path copy = scratch("cache-edited");
  fs::copy(asl(), copy, fs::copy_options::recursive);
  Profile p = ProfileFor(copy);
  p.data.time_window = {0, 1};
  p.data.detection_cache = scratch("cache-edited-detections").string();
  EXPECT_FALSE(Load(p).dataset.cameras.at(0).detection->from_cache);
  EXPECT_TRUE(Load(p).dataset.cameras.at(0).detection->from_cache);
  KalibrTarget t = scenario_.target;
  t.values["tagSize"] = 0.09;
  WriteKalibrTarget((copy / "target.yaml").string(), t);
  const Loaded third = Load(p);
  EXPECT_FALSE(third.dataset.cameras.at(0).detection->from_cache);
  EXPECT_THAT(third.all(), HasSubstr("the target changed"));
}

// A rig with two cameras: both are loaded and detected (each with its own cache), and data.camera
// picks the one calibrated.
TEST_F(ImageSourcesTest, EveryCameraOfTheRigIsLoaded) {
  const fs::path two = scratch("two-cameras");
  fs::copy(asl(), two, fs::copy_options::recursive);
  auto cams = ReadKalibrCamchain((two / "camchain.yaml").string());
  cams.push_back(cams[0]);
  cams[1].name = "cam1";
  WriteKalibrCamchain((two / "camchain.yaml").string(), cams);
  fs::create_directories(two / "mav0" / "cam1");
  fs::copy_file(two / "mav0" / "cam0" / "data.csv", two / "mav0" / "cam1" / "data.csv");
  fs::create_directory_symlink(two / "mav0" / "cam0" / "data", two / "mav0" / "cam1" / "data");
  Profile p = ProfileFor(two);
  p.data.time_window = {0, 1.5};
  const fs::path out = scratch("two-cameras-out");
  const Loaded l = Load(p, out.string());
  ASSERT_EQ(l.dataset.cameras.size(), 2u);
  EXPECT_EQ(l.dataset.cameras[1].name, "cam1");
  ExpectSameFrames(l.dataset.cameras[0].frames, l.dataset.cameras[1].frames, 0.0);
  EXPECT_TRUE(fs::exists(out / "detections" / "cam0" / "detection.yaml"));
  EXPECT_TRUE(fs::exists(out / "detections" / "cam1" / "detection.yaml"));
  p.data.camera = "cam1";
  p.model.time_offset = false;
  const auto fit = BuildCalibration(l.dataset, p, registry_, {});
  EXPECT_EQ(fit->camera_index, 1);
}

// Kalibr's bagcreater layout (imu0.csv with its header row, cam0/<t_ns>.png) loads to the same
// measurements as the ASL folder it was made from.
TEST_F(ImageSourcesTest, KalibrFolderMatchesTheAslFolder) {
  const fs::path kf = scratch("kalibr-folder");
  fs::create_directories(kf / "cam0");
  for (const char* f : {"camchain.yaml", "imu.yaml", "target.yaml"}) fs::copy_file(asl() / f, kf / f);
  for (const auto& e : fs::directory_iterator(asl() / "mav0" / "cam0" / "data"))
    fs::copy_file(e.path(), kf / "cam0" / e.path().filename());
  {
    std::ifstream in(asl() / "mav0" / "imu0" / "data.csv");
    std::ofstream out(kf / "imu0.csv");
    out << "timestamp,omega_x,omega_y,omega_z,alpha_x,alpha_y,alpha_z\n";
    std::string line;
    while (std::getline(in, line))
      if (!line.empty() && line[0] != '#') out << line << "\n";
  }
  std::ofstream(kf / "cam0" / "notes.txt") << "not an image";
  const Loaded a = Load(ProfileFor(asl()));
  const Loaded k = Load(ProfileFor(kf, "kalibr-folder"));
  EXPECT_THAT(k.all(), HasSubstr("notes.txt"));
  ASSERT_EQ(a.dataset.imu.samples.size(), k.dataset.imu.samples.size());
  for (size_t i = 0; i < a.dataset.imu.samples.size(); ++i) {
    ASSERT_EQ(a.dataset.imu.samples[i].t_ns, k.dataset.imu.samples[i].t_ns);
    ASSERT_EQ(a.dataset.imu.samples[i].accel, k.dataset.imu.samples[i].accel);
  }
  ExpectSameFrames(a.dataset.cameras.at(0).frames, k.dataset.cameras.at(0).frames, 0.0);
}

// A board with more tags than the YAML says, and a YAML whose grid is wider than the board: both are
// named. (A wrong tag size cannot be seen in images: it only scales the board.)
TEST_F(ImageSourcesTest, ATargetYamlThatDoesNotMatchTheBoardIsNamed) {
  auto run = [&](int rows, int cols) {
    const fs::path copy = scratch("mismatch-" + std::to_string(rows) + "x" + std::to_string(cols));
    fs::copy(asl(), copy, fs::copy_options::recursive);
    KalibrTarget t = scenario_.target;
    t.values["tagRows"] = rows;
    t.values["tagCols"] = cols;
    WriteKalibrTarget((copy / "target.yaml").string(), t);
    Profile p = ProfileFor(copy);
    p.data.time_window = {0, 2};
    return Load(p);
  };
  const Loaded smaller = run(5, 5);
  EXPECT_THAT(smaller.all(), HasSubstr("outside the target YAML's aprilgrid 5x5"));
  const Loaded wider = run(6, 7);
  EXPECT_THAT(wider.all(), HasSubstr("do not lie where the target YAML's aprilgrid 6x7"));
  // And the right YAML gives neither warning.
  Profile p = ProfileFor(asl());
  p.data.time_window = {0, 2};
  const Loaded right = Load(p);
  EXPECT_TRUE(right.warnings.empty()) << right.all();
}

// The coverage report's distances and viewing angles are those of the simulated trajectory.
TEST_F(ImageSourcesTest, CoverageReportsTheTrueDistancesAndAngles) {
  const Loaded l = Load(ProfileFor(asl()));
  const CameraStream& cam = l.dataset.cameras.at(0);
  const CameraCoverage c = AnalyzeCoverage(cam, *l.dataset.target);
  EXPECT_EQ(c.frames, static_cast<int>(cam.frames.size()));
  EXPECT_GT(c.frames_with_pose, c.frames_with_target * 9 / 10);
  // The same figures from the truth, over the frames the detector used.
  std::vector<double> distance, angle;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int id = 0; id < l.dataset.target->num_points(); ++id) centre += l.dataset.target->Point(id) / l.dataset.target->num_points();
  ASSERT_EQ(truth_.T_cam_target.size(), cam.frames.size());
  for (size_t i = 0; i < cam.frames.size(); ++i) {
    if (cam.frames[i].corners.empty()) continue;
    const Pose T_target_cam = truth_.T_cam_target[i].Inverse();
    distance.push_back((T_target_cam.t - centre).norm());
    angle.push_back(std::acos(-T_target_cam.R.col(2).z()) * 180 / M_PI);
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  // PnP on 0.5 px corners at ~1 m: distance to about a millimetre, angle to a fraction of a degree.
  EXPECT_NEAR(median(c.distance_m), median(distance), 0.005);
  EXPECT_NEAR(median(c.view_angle_deg), median(angle), 0.5);
  EXPECT_GT(c.covered_fraction, 0.0);
  EXPECT_LE(c.covered_fraction, 1.0);
  long heat_total = 0;
  for (int n : c.heat) heat_total += n;
  EXPECT_EQ(heat_total, c.corners);
}

#ifdef VICAL_HAVE_ROSBAG

class RosbagTest : public ImageSourcesTest {
 protected:
  static fs::path Bag(const std::string& encoding) {
    const fs::path dir = scratch("bag-" + encoding);
    const fs::path bag = dir / "recording.bag";
    if (!fs::exists(bag)) {
      fs::create_directories(dir);
      // The YAML files beside the bag, with Kalibr's rostopic keys.
      auto cams = ReadKalibrCamchain((asl() / "camchain.yaml").string());
      cams[0].rostopic = encoding == "png" || encoding == "jpeg" ? "/cam0/image_raw/compressed" : "/cam0/image_raw";
      WriteKalibrCamchain((dir / "camchain.yaml").string(), cams);
      fs::copy_file(asl() / "imu.yaml", dir / "imu.yaml");
      std::ofstream(dir / "imu.yaml", std::ios::app) << "\nrostopic: /imu0\n";
      fs::copy_file(asl() / "target.yaml", dir / "target.yaml");
      RosbagWriteOptions o;
      o.encoding = encoding;
      WriteAslAsRosbag(asl().string(), bag.string(), o);
    }
    return bag;
  }
};

// The bag written from the ASL folder reads back to the same measurements and calibrates to the same
// result.
TEST_F(RosbagTest, RoundTripsTheAslFolderAndItsCalibration) {
  const Loaded a = Load(ProfileFor(asl()));
  const Loaded b = Load(ProfileFor(Bag("mono8"), "rosbag"));
  EXPECT_TRUE(b.warnings.empty()) << b.all();
  ASSERT_EQ(a.dataset.imu.samples.size(), b.dataset.imu.samples.size());
  for (size_t i = 0; i < a.dataset.imu.samples.size(); ++i) {
    ASSERT_EQ(a.dataset.imu.samples[i].t_ns, b.dataset.imu.samples[i].t_ns);
    ASSERT_EQ(a.dataset.imu.samples[i].gyro, b.dataset.imu.samples[i].gyro);
    ASSERT_EQ(a.dataset.imu.samples[i].accel, b.dataset.imu.samples[i].accel);
  }
  EXPECT_EQ(a.dataset.imu.noise.gyroscope_noise_density, b.dataset.imu.noise.gyroscope_noise_density);
  ExpectSameFrames(a.dataset.cameras.at(0).frames, b.dataset.cameras.at(0).frames, 0.0);
  const Profile profile = LoadProfile(kProfiles + "sim-paper-2013.yaml");
  const CalibrationReport ra = CalibrateDataset(a.dataset, profile, registry_, {});
  const CalibrationReport rb = CalibrateDataset(b.dataset, profile, registry_, {});
  ASSERT_TRUE(ra.covariance_ok && rb.covariance_ok);
  EXPECT_EQ(ra.solver.final_cost, rb.solver.final_cost);
  EXPECT_TRUE(ra.T_cam_imu.Matrix() == rb.T_cam_imu.Matrix());
  EXPECT_EQ(ra.timeshift_cam_imu_s, rb.timeshift_cam_imu_s);
}

// A rig's further IMU through a bag (issue 14): WriteAslAsRosbag (vical convert) writes /imu1 beside
// /imu0, and the rosbag source reads it back, its topic from imu1.yaml's rostopic, to the ASL
// folder's samples and noise exactly.
TEST_F(RosbagTest, AFurtherImuRoundTripsThroughTheBag) {
  const fs::path folder = scratch("asl-two-imus"), dir = scratch("bag-two-imus");
  if (!fs::exists(folder)) {
    fs::copy(asl(), folder, fs::copy_options::recursive);
    {
      // imu1: imu0's samples 1.7 ms later on its clock, its axes swapped (any stream will do here).
      std::ifstream in(asl() / "mav0" / "imu0" / "data.csv");
      fs::create_directories(folder / "mav0" / "imu1");
      std::ofstream out(folder / "mav0" / "imu1" / "data.csv");
      out.precision(12);
      std::string line;
      std::getline(in, line);
      out << line << "\n";
      while (std::getline(in, line)) {
        std::istringstream row(line);
        long long t;
        char comma;
        double v[6];
        row >> t;
        for (double& x : v) row >> comma >> x;
        out << t + 1'700'000 << "," << v[1] << "," << -v[0] << "," << v[2] << "," << v[4] << "," << -v[3] << "," << v[5]
            << "\n";
      }
    }
    std::ofstream(folder / "imu1.yaml") << "rostopic: /imu1\nupdate_rate: 200\naccelerometer_noise_density: 0.002\n"
                                           "accelerometer_random_walk: 0.0003\ngyroscope_noise_density: 0.0002\n"
                                           "gyroscope_random_walk: 2.0e-5\n";
    fs::create_directories(dir);
    for (const char* f : {"camchain.yaml", "imu.yaml", "imu1.yaml", "target.yaml"}) fs::copy_file(folder / f, dir / f);
    std::ofstream(dir / "imu.yaml", std::ios::app) << "\nrostopic: /imu0\n";
    RosbagWriteOptions o;
    WriteAslAsRosbag(folder.string(), (dir / "recording.bag").string(), o);
  }
  Profile pa = ProfileFor(folder), pb = ProfileFor(dir / "recording.bag", "rosbag");
  pa.data.imus = pb.data.imus = {"imu0", "imu1"};
  const Loaded a = Load(pa), b = Load(pb);
  ASSERT_EQ(a.dataset.more_imus.size(), 1u);
  ASSERT_EQ(b.dataset.more_imus.size(), 1u);
  const ImuStream &x = a.dataset.more_imus[0], &y = b.dataset.more_imus[0];
  EXPECT_EQ(y.name, "imu1");
  ASSERT_EQ(x.samples.size(), y.samples.size());
  for (size_t i = 0; i < x.samples.size(); ++i) {
    ASSERT_EQ(x.samples[i].t_ns, y.samples[i].t_ns);
    ASSERT_EQ(x.samples[i].gyro, y.samples[i].gyro);
    ASSERT_EQ(x.samples[i].accel, y.samples[i].accel);
  }
  EXPECT_EQ(y.noise.gyroscope_noise_density, 0.0002);
  EXPECT_EQ(x.noise.accelerometer_random_walk, y.noise.accelerometer_random_walk);
  // Without its YAML the IMU is named.
  fs::remove(dir / "imu1.yaml");
  try {
    Load(pb);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("IMU 'imu1' has no"));
  }
}

// A camera calibration of the rendered images (the renderer and the detector, not the estimator's
// projection, made the corners): the lens the simulator rendered with, within 4 sigma, from the
// images (cached for the next run), and the same from the bag written from the folder.
TEST_F(RosbagTest, CameraCalibrationOfTheRenderedImagesRecoversTheLensFromTheFolderAndTheBag) {
  const fs::path out = scratch("calibrate-cameras");
  const Loaded a = Load(ProfileFor(asl()), out.string(), /*cameras_only=*/true);
  ASSERT_TRUE(a.dataset.cameras.at(0).detection.has_value());
  EXPECT_TRUE(a.dataset.imu.samples.empty());
  const CameraCalibrationResult r = CalibrateCameras(a.dataset, {});
  ASSERT_TRUE(r.covariance_ok);
  const CalibratedCamera& cal = r.cameras.at(0);
  for (size_t i = 0; i < truth_.intrinsics.size(); ++i)
    EXPECT_LT(std::abs(cal.model->intrinsics()[i] - truth_.intrinsics[i]), 4 * cal.intrinsics_sigma[i])
        << "intrinsic " << i << ": " << cal.model->intrinsics()[i] << " +- " << cal.intrinsics_sigma[i] << ", true "
        << truth_.intrinsics[i];
  for (size_t i = 0; i < truth_.distortion_coeffs.size(); ++i)
    EXPECT_LT(std::abs(cal.model->distortion()[i] - truth_.distortion_coeffs[i]), 4 * cal.distortion_sigma[i])
        << "distortion " << i << ": " << cal.model->distortion()[i] << " +- " << cal.distortion_sigma[i] << ", true "
        << truth_.distortion_coeffs[i];
  EXPECT_TRUE(Load(ProfileFor(asl()), out.string(), true).dataset.cameras.at(0).detection->from_cache);
  const Loaded b = Load(ProfileFor(Bag("mono8"), "rosbag"), "", /*cameras_only=*/true);
  EXPECT_TRUE(b.dataset.imu.samples.empty());
  ExpectSameFrames(a.dataset.cameras.at(0).frames, b.dataset.cameras.at(0).frames, 0.0);
  const CameraCalibrationResult rb = CalibrateCameras(b.dataset, {});
  EXPECT_EQ(rb.cameras.at(0).model->intrinsics(), cal.model->intrinsics());
}

// Every supported encoding gives the mono8 detections: colour and PNG exactly (the same grey
// values), mono16 (8-bit values x 257, stretched back by its percentiles) within 0.05 px.
TEST_F(RosbagTest, EveryImageEncodingGivesTheSameDetections) {
  auto load = [&](const std::string& encoding) {
    Profile p = ProfileFor(Bag(encoding), "rosbag");
    p.data.time_window = {0, 2};
    return Load(p);
  };
  const Loaded mono8 = load("mono8");
  const auto& ref = mono8.dataset.cameras.at(0).frames;
  // The window counts from the bag's first message (an IMU sample): the frames of the first 2 s.
  const int64_t begin = ReadAslImuCsv((asl() / "mav0" / "imu0" / "data.csv").string()).front().t_ns;
  size_t expected = 0;
  for (const AslImage& im : ReadAslImageList((asl() / "mav0" / "cam0" / "data.csv").string()))
    expected += im.t_ns <= begin + 2'000'000'000;
  EXPECT_EQ(ref.size(), expected);
  EXPECT_GE(ref.size(), 20u);
  for (const char* e : {"rgb8", "bgr8", "png"}) {
    SCOPED_TRACE(e);
    const Loaded l = load(e);
    EXPECT_TRUE(l.warnings.empty()) << l.all();
    ExpectSameFrames(ref, l.dataset.cameras.at(0).frames, 0.0);
  }
  const Loaded mono16 = load("mono16");
  ExpectSameFrames(ref, mono16.dataset.cameras.at(0).frames, 0.05);
}

// The direct error's pixels, kept in the detection pass (PixelCaptureOptions): in every frame with
// the target, thousands of pixels (about max_pixels), each on a gradient above tau or within the
// margin of one, none saturated, all inside the image; none in frames without it; 8 bytes each
// (stated per frame). A mono16 bag of the same images keeps the same pixels at the same levels (the
// 8-bit scale: its levels over 257).
TEST_F(RosbagTest, DirectPixelsAreKeptInTheDetectionPassAndThe16BitImagesGiveTheSame) {
  auto load = [&](const fs::path& path, const std::string& source) {
    DataSourceRequest req;
    req.path = path.string();
    req.window = {0, 2};
    req.pixel_capture.enabled = true;
    return registry_.CreateDataSource(source)->Load(req);
  };
  const Dataset folder = load(asl(), "asl");
  const auto& frames = folder.cameras.at(0).frames;
  EXPECT_TRUE(folder.cameras.at(0).detection && folder.cameras.at(0).detection->problems.empty());
  ASSERT_GE(frames.size(), 20u);
  const PixelCaptureOptions o;
  size_t with_target = 0, pixels = 0;
  for (const CameraFrame& f : frames) {
    if (f.corners.size() < 4) {
      EXPECT_TRUE(f.pixels.empty());
      continue;
    }
    ++with_target;
    pixels += f.pixels.size();
    EXPECT_GT(f.pixels.size(), 1000u);
    // The lattice keeps k-th pixels of those that pass: at most max_pixels, give or take the
    // lattice's unevenness (a quarter).
    EXPECT_LT(f.pixels.size(), 1.25 * o.max_pixels);
    // Against the image itself: each pixel's own gradient, or one within the margin, is above tau.
    const AslImage* listed = nullptr;
    static const auto list = ReadAslImageList((asl() / "mav0" / "cam0" / "data.csv").string());
    for (const AslImage& im : list)
      if (im.t_ns == f.t_ns) listed = &im;
    ASSERT_TRUE(listed);
    const cv::Mat img = cv::imread((asl() / "mav0" / "cam0" / "data" / listed->file).string(), cv::IMREAD_GRAYSCALE);
    auto gradient = [&](int u, int v) {
      if (u < 1 || v < 1 || u + 1 >= img.cols || v + 1 >= img.rows) return 0.0;
      const double gx = 0.5 * (img.at<uint8_t>(v, u + 1) - img.at<uint8_t>(v, u - 1));
      const double gy = 0.5 * (img.at<uint8_t>(v + 1, u) - img.at<uint8_t>(v - 1, u));
      return std::sqrt(gx * gx + gy * gy);
    };
    for (const FramePixel& p : f.pixels) {
      ASSERT_LT(p.u, img.cols);
      ASSERT_LT(p.v, img.rows);
      ASSERT_EQ(p.level, img.at<uint8_t>(p.v, p.u));
      ASSERT_LT(p.level, o.saturation);
      bool near_edge = false;
      for (int dv = -o.margin_px; dv <= o.margin_px && !near_edge; ++dv)
        for (int du = -o.margin_px; du <= o.margin_px && !near_edge; ++du)
          near_edge = gradient(p.u + du, p.v + dv) > o.gradient_threshold;
      ASSERT_TRUE(near_edge) << p.u << ", " << p.v;
    }
  }
  ASSERT_GT(with_target, 10u);
  RecordProperty("pixels_per_frame", static_cast<int>(pixels / with_target));
  RecordProperty("bytes_per_frame", static_cast<int>(pixels / with_target * sizeof(FramePixel)));
  EXPECT_EQ(sizeof(FramePixel), 8u);
  // The same images as mono16 in a bag.
  const Dataset sixteen = load(Bag("mono16"), "rosbag");
  const auto& frames16 = sixteen.cameras.at(0).frames;
  ASSERT_EQ(frames16.size(), frames.size());
  size_t same = 0, total = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    std::map<std::pair<int, int>, float> a;
    for (const FramePixel& p : frames[k].pixels) a[{p.u, p.v}] = p.level;
    total += a.size();
    for (const FramePixel& p : frames16[k].pixels) {
      const auto it = a.find({p.u, p.v});
      if (it != a.end() && std::abs(p.level - it->second) < 1e-4f) ++same;
    }
  }
  // The hull comes from the detected corners, which move by hundredths of a pixel between the
  // two (ExpectSameFrames' 0.05 px): a pixel on the hull's edge may fall either way.
  EXPECT_GT(same, 0.995 * total) << same << " of " << total;
}

// The recorder's clock steps back by 3 s at 5 s into the 8-s bag (header stamps only: the messages
// still arrive in order): the part before the step (5 s) is kept in every stream, named in a note,
// with the measurements the unjumped bag has there; the 3 s after it are not joined or interleaved.
// Messages out of stamp order by less than half a second are a reordering, not a jump: sorted; so is a
// single message stamped far back.
TEST_F(RosbagTest, ClockJumpKeepsOnePartOfEveryStream) {
  const fs::path bag = Bag("mono8");
  const int64_t t0 = ReadAslImuCsv((asl() / "mav0" / "imu0" / "data.csv").string()).front().t_ns;
  const int64_t jump_at = t0 + 5'000'000'000, back = 3'000'000'000;
  const fs::path dir = scratch("bag-clock-jump");
  fs::create_directories(dir);
  for (const char* f : {"camchain.yaml", "imu.yaml", "target.yaml"}) fs::copy_file(bag.parent_path() / f, dir / f, fs::copy_options::overwrite_existing);
  const fs::path jumped = dir / "recording.bag";
  testing::RewriteBagStamps(bag.string(), jumped.string(), [&](int64_t t) { return t < jump_at ? t : t - back; });
  const Loaded whole = Load(ProfileFor(bag, "rosbag"));
  const Loaded l = Load(ProfileFor(jumped, "rosbag"));
  ASSERT_EQ(l.dataset.notes.size(), 2u) << l.all();  // the IMU topic and the camera topic
  EXPECT_THAT(l.all(), HasSubstr("topic /imu0: the timestamps step back (by 2.995 s at message 1000)"));
  EXPECT_THAT(l.all(), HasSubstr("topic /cam0/image_raw: the timestamps step back"));
  std::vector<ImuSample> before;
  for (const ImuSample& s : whole.dataset.imu.samples)
    if (s.t_ns < jump_at) before.push_back(s);
  ASSERT_EQ(l.dataset.imu.samples.size(), before.size());
  for (size_t i = 0; i < before.size(); ++i) ASSERT_EQ(l.dataset.imu.samples[i].t_ns, before[i].t_ns);
  std::vector<CameraFrame> frames;
  for (const CameraFrame& f : whole.dataset.cameras.at(0).frames)
    if (f.t_ns < jump_at) frames.push_back(f);
  ExpectSameFrames(frames, l.dataset.cameras.at(0).frames, 0.0);

  // Every 40th IMU message stamped 7 ms later (behind the next one: out of stamp order by 2 ms) is
  // sorted back into place, with no note.
  const fs::path shuffled = dir / "reordered.bag";
  testing::RewriteBagStamps(bag.string(), shuffled.string(), [&](int64_t t) {
    const int64_t k = (t - t0) / 5'000'000;  // the IMU's 5-ms sample index (images fall between)
    return (t - t0) % 5'000'000 == 0 && k % 40 == 1 ? t + 7'000'000 : t;
  });
  fs::rename(shuffled, dir / "recording.bag");
  const Loaded r = Load(ProfileFor(dir / "recording.bag", "rosbag"));
  EXPECT_TRUE(r.dataset.notes.empty()) << r.all();
  EXPECT_TRUE(std::is_sorted(r.dataset.imu.samples.begin(), r.dataset.imu.samples.end(),
                             [](const ImuSample& a, const ImuSample& b) { return a.t_ns < b.t_ns; }));

  // One IMU message stamped 2 s back in the middle, the old clock's stamps going on after it: a late
  // message, not a jump (no note), sorted into place with every sample kept.
  const int64_t late = t0 + 4'000'000'000;
  testing::RewriteBagStamps(bag.string(), shuffled.string(), [&](int64_t t) { return t == late ? t - 1'999'000'000 : t; });
  fs::rename(shuffled, dir / "recording.bag");
  const Loaded one = Load(ProfileFor(dir / "recording.bag", "rosbag"));
  EXPECT_TRUE(one.dataset.notes.empty()) << one.all();
  EXPECT_EQ(one.dataset.imu.samples.size(), whole.dataset.imu.samples.size());
  EXPECT_TRUE(std::is_sorted(one.dataset.imu.samples.begin(), one.dataset.imu.samples.end(),
                             [](const ImuSample& a, const ImuSample& b) { return a.t_ns < b.t_ns; }));
}

TEST_F(RosbagTest, BadBagsAreNamed) {
  const fs::path bag = Bag("mono8");
  // A topic the bag does not have: named, with the topics it has.
  Profile p = ProfileFor(bag, "rosbag");
  p.data.topics["cam0"] = "/camera/left";
  try {
    Load(p);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("no topic '/camera/left'"));
    EXPECT_THAT(e.what(), HasSubstr("/cam0/image_raw (sensor_msgs/Image)"));
  }
  // The IMU topic given as the image topic: the type is named.
  p.data.topics["cam0"] = "/imu0";
  try {
    Load(p);
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("topic '/imu0' holds sensor_msgs/Imu"));
  }
  auto rig_beside = [&](const fs::path& other_bag) {
    fs::create_directories(other_bag.parent_path());
    for (const char* f : {"camchain.yaml", "imu.yaml", "target.yaml"}) fs::copy_file(bag.parent_path() / f, other_bag.parent_path() / f);
  };
  // Images in an encoding vical does not read: each counted, the first named with the topic, the
  // other frames used.
  const fs::path odd = scratch("odd-encoding") / "recording.bag";
  rig_beside(odd);
  fs::copy_file(bag, odd);
  const Loaded good = Load(ProfileFor(bag, "rosbag"));
  std::vector<RawImageMessage> yuv(3);
  for (size_t k = 0; k < yuv.size(); ++k) {
    // Between the frames of the 2013 scenario's 20 Hz camera.
    yuv[k].t_ns = good.dataset.cameras[0].frames[10 + k].t_ns + 25'000'000;
    yuv[k].encoding = "yuv422";
    yuv[k].width = 752;
    yuv[k].height = 480;
    yuv[k].step = 2 * 752;
    yuv[k].data.assign(yuv[k].step * 480, 128);
  }
  AppendRawImages(odd.string(), "/cam0/image_raw", yuv);
  const Loaded with_odd = Load(ProfileFor(odd, "rosbag"));
  EXPECT_THAT(with_odd.all(), HasSubstr("/cam0/image_raw, message 12: encoding 'yuv422' is not supported"));
  const size_t n = good.dataset.cameras[0].frames.size();
  EXPECT_THAT(with_odd.all(), HasSubstr("3 of " + std::to_string(n + 3) + " images of " + odd.string() +
                                        " topic /cam0/image_raw could not be used"));
  const auto& det = with_odd.dataset.cameras[0].detection;
  ASSERT_TRUE(det.has_value());
  EXPECT_EQ(det->skipped, 3);
  EXPECT_EQ(det->with_target, good.dataset.cameras[0].detection->with_target);
  // A bag cut short (a recording that was killed): named, whatever part of it fails.
  const fs::path cut = scratch("cut") / "recording.bag";
  rig_beside(cut);
  fs::copy_file(bag, cut);
  fs::resize_file(cut, fs::file_size(bag) / 2);
  try {
    Load(ProfileFor(cut, "rosbag"));
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(cut.string()));
    // Found before librosbag-storage opens it (CheckBagStructure): the record that does not fit.
    EXPECT_THAT(e.what(), HasSubstr("damaged at byte"));
    std::printf("truncated bag: %s\n", e.what());
  }
  // Not a bag at all.
  const fs::path junk = scratch("junk") / "recording.bag";
  rig_beside(junk);
  std::ofstream(junk) << "this is not a bag";
  try {
    Load(ProfileFor(junk, "rosbag"));
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("cannot be read as a ROS1 bag"));
  }
}

#else
TEST(RosbagTest, Skipped) { GTEST_SKIP() << "vical was built without the rosbag source (librosbag-storage-dev missing)"; }
#endif

}  // namespace
}  // namespace vical

// Checkerboard recordings as users make them (issue 21): 40 s of fast motion rendered with 3 ms of
// motion blur over the exposure, defocus, uneven light and noise (profiles/scenarios/
// checkerboard-blur.yaml), detected from the images and calibrated; the same detections with 2 % of
// frames given turned ids; and deliberately broken recordings that must end as failed calibrations.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "core/estimator/initializer.h"
#include "core/geometry/so3.h"
#include "core/io/asl_writer.h"
#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "core/util/time.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

const std::string kProfiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";

// The rendered recording, made and detected once: CTest runs every test in its own process, so
// the images and their detection cache are kept beside the test executable, keyed by the
// executable's modification time (a rebuilt renderer or detector renders and detects anew), under
// a file lock (tests run in parallel).
std::filesystem::path RecordingFolder() {
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe");
  const auto stamp = std::to_string(std::filesystem::last_write_time(exe).time_since_epoch().count());
  const std::filesystem::path dir = exe.parent_path() / "checkerboard-blur-recording";
  std::filesystem::create_directories(dir);
  const int lock = ::open((dir / "lock").c_str(), O_CREAT | O_RDWR, 0644);
  ::flock(lock, LOCK_EX);
  std::string have;
  std::ifstream(dir / "stamp") >> have;
  if (have != stamp) {
    std::filesystem::remove_all(dir / "data");
    std::filesystem::remove_all(dir / "out");
    std::filesystem::remove(dir / "stamp");
  }
  return dir;  // the lock is held until the process ends
}
struct Recording {
  PluginRegistry registry;
  Scenario scenario;
  SimulationTruth truth;
  Dataset exact;     // the simulator's noise-free corners
  Dataset detected;  // detected in the rendered images
};

class CheckerboardRecording : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    rec_ = new Recording;
    RegisterBuiltinPlugins(&rec_->registry);
    rec_->scenario = LoadScenario(kProfiles + "scenarios/checkerboard-blur.yaml");
    rec_->scenario.pixel_noise_px = 0;  // the in-memory corners are the truth
    rec_->exact = Simulate(rec_->scenario, rec_->registry, 0, &rec_->truth);
    const std::filesystem::path dir = RecordingFolder();
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe");
    const auto stamp = std::to_string(std::filesystem::last_write_time(exe).time_since_epoch().count());
    if (!std::filesystem::exists(dir / "stamp")) {
      WriteSimulation(rec_->scenario, rec_->exact, rec_->truth, (dir / "data").string());
      std::ofstream(dir / "stamp") << stamp;
    }
    Profile p;
    p.data.path = (dir / "data").string();
    LoadOptions load;
    load.output_dir = (dir / "out").string();  // detections cached in out/detections
    rec_->detected = LoadDataset(p, rec_->registry, {}, load);
  }
  static void TearDownTestSuite() { delete rec_; }

  // The profile for this recording: the corner noise that the detections show (a first fit's RMS
  // per component), so that the reported sigmas describe the estimate.
  static Profile CalibratedProfile() {
    static double sigma_px = 0;
    if (sigma_px == 0) {
      const CalibrationReport first = CalibrateDataset(rec_->detected, Profile(), rec_->registry, {});
      sigma_px = first.residuals.at("reprojection").rms / std::sqrt(2.0);
    }
    Profile p;
    p.estimation.camera.sigma_px = sigma_px;
    return p;
  }

  // Every estimate within 4 of its sigmas of the truth.
  static void ExpectWithinFourSigma(const CalibrationReport& r, const std::string& what) {
    ASSERT_TRUE(r.covariance_ok) << what;
    const Pose& truth = rec_->truth.T_cam_imu;
    const Eigen::Vector3d dt = r.T_cam_imu.t - truth.t;
    const Eigen::Vector3d dr = LogSO3(Eigen::Matrix3d(r.T_cam_imu.R * truth.R.transpose()));
    for (int i = 0; i < 3; ++i) {
      EXPECT_LT(std::abs(dt[i]), 4 * r.sigma_translation_m[i]) << what << ": translation " << i << " off by "
                                                              << dt[i] * 1e3 << " mm";
      EXPECT_LT(std::abs(dr[i]), 4 * r.sigma_rotation_rad[i]) << what << ": rotation " << i << " off by "
                                                             << dr[i] * 180 / M_PI << " deg";
    }
    EXPECT_LT(std::abs(r.timeshift_cam_imu_s - rec_->truth.timeshift_cam_imu_s), 4 * r.sigma_timeshift_s) << what;
  }

  static Recording* rec_;
};
Recording* CheckerboardRecording::rec_ = nullptr;

TEST_F(CheckerboardRecording, IdsAreConsistentInEveryFrame) {
  const auto& exact = rec_->exact.cameras.at(0).frames;
  const auto& detected = rec_->detected.cameras.at(0).frames;
  ASSERT_EQ(exact.size(), detected.size());
  const int n_points = rec_->detected.target->num_points();
  int with_board = 0, found = 0;
  for (size_t i = 0; i < exact.size(); ++i) {
    std::map<int, Eigen::Vector2d> truth;
    for (const auto& c : exact[i].corners) truth[c.point_id] = c.uv;
    bool inside = static_cast<int>(truth.size()) == n_points;
    for (const auto& [id, uv] : truth)
      inside = inside && uv.x() > 15 && uv.y() > 15 && uv.x() < 752 - 16 && uv.y() < 480 - 16;
    with_board += inside ? 1 : 0;
    found += inside && !detected[i].corners.empty() ? 1 : 0;
    // Every detected corner lies at the true projection of its id: a turned or shifted board
    // would put ids a square or more away.
    for (const auto& c : detected[i].corners) {
      const auto it = truth.find(c.point_id);
      ASSERT_NE(it, truth.end()) << "frame " << i << ": id " << c.point_id << " is not in view";
      EXPECT_LT((c.uv - it->second).norm(), 0.5) << "frame " << i << " id " << c.point_id;
    }
  }
  std::printf("board fully in view (15 px from the border) in %d frames, detected in %d\n", with_board, found);
  EXPECT_GE(found, 0.95 * with_board);

  // The criterion, without the truth: PnP poses of consecutive detected frames differ by
  // less than the motion allows (the gyroscope's largest rate over their time difference).
  double max_rate = 0;
  for (const auto& s : rec_->detected.imu.samples) max_rate = std::max(max_rate, s.gyro.norm());
  const auto& cam = rec_->detected.cameras.at(0);
  bool have_prev = false;
  Pose prev;
  int64_t prev_t = 0;
  int compared = 0;
  for (const auto& f : cam.frames) {
    Pose T;
    double rms = 0;
    if (f.corners.empty() || !EstimateFramePose(*cam.model, *rec_->detected.target, f, 5.0, &T, &rms)) {
      have_prev = false;
      continue;
    }
    if (have_prev) {
      const double dt = NsToSeconds(f.t_ns - prev_t);
      EXPECT_LT(RotationAngle(prev.R.transpose() * T.R), max_rate * dt * 1.2 + 2 * M_PI / 180) << "frame at " << f.t_ns;
      ++compared;
    }
    have_prev = true;
    prev = T;
    prev_t = f.t_ns;
  }
  EXPECT_GT(compared, 400);
}

TEST_F(CheckerboardRecording, CalibratesWithinItsSigmasOfTheTruth) {
  const CalibrationReport r = CalibrateDataset(rec_->detected, CalibratedProfile(), rec_->registry, {});
  EXPECT_TRUE(r.valid) << (r.invalid_reasons.empty() ? "" : r.invalid_reasons.front());
  std::printf("corner noise %.4f px per component; sigmas %.3f %.3f %.3f mm, time offset %.1f us; %zu frames rejected\n",
              CalibratedProfile().estimation.camera.sigma_px, r.sigma_translation_m.x() * 1e3,
              r.sigma_translation_m.y() * 1e3, r.sigma_translation_m.z() * 1e3, r.sigma_timeshift_s * 1e6,
              r.init.rejected_frames.size());
  ExpectWithinFourSigma(r, "detected corners");
  EXPECT_LE(r.init.rejected_frames.size(), 5u) << "correct detections are not rejected";
}

// 2 % of the frames with detections get ids turned by half a turn (id -> n - 1 - id), singly and as
// one run of 8 consecutive frames: every one of them is rejected and listed, and the result stays
// within 4 sigma.
TEST_F(CheckerboardRecording, FramesWithTurnedIdsAreRejectedAndListed) {
  Dataset d = rec_->detected;
  auto& frames = d.cameras.at(0).frames;
  const int n_points = d.target->num_points();
  std::vector<size_t> with_corners;
  for (size_t i = 0; i < frames.size(); ++i)
    if (!frames[i].corners.empty()) with_corners.push_back(i);
  std::mt19937 rng(21);
  std::set<size_t> turned;
  for (size_t k = 300; k < 308; ++k) turned.insert(with_corners[k]);
  while (turned.size() < 8 + with_corners.size() / 50)
    turned.insert(with_corners[std::uniform_int_distribution<size_t>(10, with_corners.size() - 10)(rng)]);
  for (size_t i : turned) {
    for (auto& c : frames[i].corners) c.point_id = n_points - 1 - c.point_id;
    std::sort(frames[i].corners.begin(), frames[i].corners.end(),
              [](const auto& a, const auto& b) { return a.point_id < b.point_id; });
  }
  const CalibrationReport r = CalibrateDataset(d, CalibratedProfile(), rec_->registry, {});
  std::set<size_t> rejected;
  for (const auto& f : r.init.rejected_frames) rejected.insert(static_cast<size_t>(f.frame_index));
  for (size_t i : turned) EXPECT_TRUE(rejected.count(i)) << "turned frame " << i << " was not rejected";
  size_t wrongly = 0;
  for (size_t i : rejected) wrongly += turned.count(i) ? 0 : 1;
  std::printf("%zu frames turned, %zu rejected, %zu of them not turned\n", turned.size(), rejected.size(), wrongly);
  EXPECT_LE(wrongly, 5u);
  EXPECT_TRUE(r.valid) << (r.invalid_reasons.empty() ? "" : r.invalid_reasons.front());
  ExpectWithinFourSigma(r, "with turned ids");
}

// Broken recordings: a short corner-only recording of the 2013 paper's scenario, then broken.
class BrokenRecording : public ::testing::Test {
 protected:
  void SetUp() override {
    RegisterBuiltinPlugins(&registry_);
    scenario_ = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
    scenario_.duration_s = 30;
    good_ = Simulate(scenario_, registry_, 0, &truth_);
  }
  // The IMU's measurements shuffled in blocks of 0.5 s under their timestamps (a driver that
  // stamps samples with the wrong times).
  Dataset ShuffledImu() const {
    Dataset d = good_;
    auto& s = d.imu.samples;
    const size_t block = 100;
    std::vector<size_t> order(s.size() / block);
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), std::mt19937(5));
    const auto original = s;
    for (size_t b = 0; b < order.size(); ++b)
      for (size_t k = 0; k < block; ++k) {
        s[b * block + k].gyro = original[order[b] * block + k].gyro;
        s[b * block + k].accel = original[order[b] * block + k].accel;
      }
    return d;
  }
  // The camchain of another camera: a lens of 17 % shorter focal length and no distortion.
  Dataset OtherCamchain() const {
    Dataset d = good_;
    KalibrCamera other = scenario_.camera;
    other.intrinsics = {380.0, 381.0, 360.0, 250.0};
    other.distortion_coeffs = {0, 0, 0, 0};
    d.cameras.at(0).model = registry_.CreateCameraModel(other);
    return d;
  }
  PluginRegistry registry_;
  Scenario scenario_;
  SimulationTruth truth_;
  Dataset good_;
};

TEST_F(BrokenRecording, TheUnbrokenRecordingIsValid) {
  const CalibrationReport r = CalibrateDataset(good_, Profile(), registry_, {});
  EXPECT_TRUE(r.valid) << (r.invalid_reasons.empty() ? "" : r.invalid_reasons.front());
}

TEST_F(BrokenRecording, ShuffledImuTimestampsFailTheCalibration) {
  const CalibrationReport r = CalibrateDataset(ShuffledImu(), Profile(), registry_, {});
  EXPECT_FALSE(r.valid);
  ASSERT_FALSE(r.invalid_reasons.empty());
  for (const auto& why : r.invalid_reasons) std::printf("  shuffled IMU: %s\n", why.c_str());
}

TEST_F(BrokenRecording, TheCamchainOfAnotherCameraFailsTheCalibration) {
  const CalibrationReport r = CalibrateDataset(OtherCamchain(), Profile(), registry_, {});
  EXPECT_FALSE(r.valid);
  bool named = false;
  for (const auto& why : r.invalid_reasons) {
    std::printf("  other camchain: %s\n", why.c_str());
    named = named || why.find("intrinsics") != std::string::npos;
  }
  EXPECT_TRUE(named) << "the reasons name the camera intrinsics as a possible cause";
}

// The command line: a failed calibration exits with code 3, results.json says "valid": false with
// the reasons, and no camchain that looks usable is left in the output folder.
TEST_F(BrokenRecording, TheCommandLineExitsNonZeroAndWritesTheVerdict) {
  testing::TempDir dir;
  const auto data = dir.path() / "data", out = dir.path() / "out";
  KalibrImu imu;
  imu.noise = good_.imu.noise;
  KalibrCamera cam = scenario_.camera;
  WriteAslDataset(ShuffledImu(), {cam}, imu, scenario_.target, data.string());
  // A camchain from an earlier, valid run in the same folder must not survive as if it were this one's.
  std::filesystem::create_directories(out);
  std::ofstream(out / "camchain-imucam.yaml") << "cam0: {}\n";
  const std::string cmd = std::string(VICAL_BINARY) + " calibrate --quiet --data " + data.string() + " --out " +
                          out.string() + " > " + (dir.path() / "log.txt").string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3);
  std::ifstream f(out / "results.json");
  std::stringstream json;
  json << f.rdbuf();
  EXPECT_NE(json.str().find("\"valid\": false"), std::string::npos) << json.str().substr(0, 300);
  EXPECT_NE(json.str().find("residuals are"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out / "camchain-imucam.yaml"));
  EXPECT_TRUE(std::filesystem::exists(out / "failed-camchain-imucam.yaml"));
  std::ifstream log(dir.path() / "log.txt");
  std::stringstream text;
  text << log.rdbuf();
  EXPECT_NE(text.str().find("CALIBRATION FAILED"), std::string::npos);
}

}  // namespace
}  // namespace vical

// Degenerate recordings (issue 19, item 4): the rig resting for long, the target out of view for
// 10 s, the IMU clipping at its range, the clock stepping back mid-recording. Each is made by
// editing the files of a simulated recording (or, for the rest, by a trajectory written here and
// fitted by the simulator's spline path), then calibrated from the folder as `vical calibrate
// --data` does. Each test asserts that a warning names the stretch with its time range and that the
// estimate lies within 4 of its sigmas of the truth, from the data that is left.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "core/geometry/so3.h"
#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "core/simulation/study.h"
#include "core/util/time.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const std::string kProfiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";

class DegenerateDataTest : public ::testing::Test {
 protected:
  void SetUp() override {
    RegisterBuiltinPlugins(&registry_);
    scenario_ = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
    scenario_.duration_s = 60;
  }
  std::string Dir() const { return (dir_.path() / "recording").string(); }
  void Simulate() {
    const Dataset d = vical::Simulate(scenario_, registry_, 0, &truth_);
    WriteSimulation(scenario_, d, truth_, Dir());
    t0_ns_ = d.imu.samples.front().t_ns;
  }
  // Rewrites a CSV of the recording row by row; `edit` may change the fields or return false to drop the row.
  void EditCsv(const std::string& rel, const std::function<bool(std::vector<std::string>*)>& edit) {
    const std::string path = Dir() + "/" + rel;
    std::ifstream in(path);
    std::ostringstream out;
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') {
        out << line << "\n";
        continue;
      }
      std::vector<std::string> f;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      if (!edit(&f)) continue;
      for (size_t i = 0; i < f.size(); ++i) out << (i ? "," : "") << f[i];
      out << "\n";
    }
    in.close();
    std::ofstream(path) << out.str();
  }
  double Rel(const std::string& stamp) const { return NsToSeconds(std::stoll(stamp) - t0_ns_); }
  CalibrationReport Calibrate(Dataset* loaded = nullptr) {
    Profile p;
    p.data.path = Dir();
    const Dataset d = LoadDataset(p, registry_, {});
    if (loaded) *loaded = d;
    return CalibrateDataset(d, p, registry_, {});
  }
  void ExpectWithinFourSigma(const CalibrationReport& r) {
    ASSERT_TRUE(r.solver.converged) << r.solver.message;
    ASSERT_TRUE(r.covariance_ok) << r.covariance_message;
    std::vector<double> err, sigma;
    CompareToTruth(r, truth_, &err, &sigma);
    for (size_t i = 0; i < err.size(); ++i)
      EXPECT_LE(std::abs(err[i]), 4 * sigma[i])
          << StudyParameterNames()[i] << " error " << err[i] << " sigma " << sigma[i];
  }
  // The warning that contains `what`, or "".
  static std::string Warning(const CalibrationReport& r, const std::string& what) {
    for (const auto& w : r.warnings)
      if (w.find(what) != std::string::npos) return w;
    return "";
  }

  PluginRegistry registry_;
  Scenario scenario_;
  SimulationTruth truth_;
  int64_t t0_ns_ = 0;
  testing::TempDir dir_;
};

// The target leaves the view from 20 s to 30 s (the detections of those frames removed).
TEST_F(DegenerateDataTest, TargetOutOfViewForTenSeconds) {
  Simulate();
  EditCsv("mav0/cam0/corners.csv", [&](std::vector<std::string>* f) {
    const double t = Rel((*f)[0]);
    return !(t >= 20 && t < 30);
  });
  Dataset d;
  const CalibrationReport r = Calibrate(&d);
  const std::string w = Warning(r, "the target is out of view");
  ASSERT_FALSE(w.empty());
  // The last frame with the target before the gap and the first after it, 50 ms apart from the cut.
  EXPECT_THAT(w, HasSubstr("from 19.9")) << w;
  EXPECT_THAT(w, HasSubstr("to 30.0")) << w;
  ASSERT_EQ(d.exclusions.size(), 1u);
  EXPECT_EQ(d.exclusions[0].kind, "target-gap");
  ASSERT_EQ(r.exclusions.size(), 1u);
  // The pose knots inside the 9.5 s left out (100 per second) have no measurement and are held.
  EXPECT_GT(r.pose_knots_held, 900);
  // None of the excluded IMU samples is in the estimate: 60 s at 200 Hz minus about 9.5 s.
  EXPECT_LT(r.imu_samples_used, static_cast<int>(51 * scenario_.imu_rate_hz));
  ExpectWithinFourSigma(r);
}

// The gyroscope's and the accelerometer's x axes clip at 80 % of their largest value; the range is
// not given, so the clipping is found in the data (runs of samples at the extreme value).
TEST_F(DegenerateDataTest, ImuClippedAtItsRangeFoundInTheData) {
  Simulate();
  double max_w = 0, max_a = 0;
  EditCsv("mav0/imu0/data.csv", [&](std::vector<std::string>* f) {
    max_w = std::max(max_w, std::abs(std::stod((*f)[1])));
    max_a = std::max(max_a, std::abs(std::stod((*f)[4])));
    return true;
  });
  int clipped = 0;
  EditCsv("mav0/imu0/data.csv", [&](std::vector<std::string>* f) {
    for (const auto& [col, limit] : {std::pair<int, double>{1, 0.8 * max_w}, {4, 0.8 * max_a}}) {
      const double v = std::stod((*f)[col]);
      if (std::abs(v) > limit) {
        std::ostringstream s;
        s.precision(17);
        s << (v > 0 ? limit : -limit);
        (*f)[col] = s.str();
        ++clipped;
      }
    }
    return true;
  });
  ASSERT_GT(clipped, 100);
  Dataset d;
  const CalibrationReport r = Calibrate(&d);
  const std::string wg = Warning(r, "the gyroscope is at its range limit");
  const std::string wa = Warning(r, "the accelerometer is at its range limit");
  ASSERT_FALSE(wg.empty());
  ASSERT_FALSE(wa.empty());
  EXPECT_THAT(wg, HasSubstr("found in the data: x axis stuck at")) << wg;
  EXPECT_THAT(wg, ::testing::ContainsRegex("stretches from [0-9.]+ s to [0-9.]+ s")) << wg;
  // Every clipped sample is inside an exclusion.
  for (const auto& s : d.imu.samples) {
    if (std::abs(s.gyro.x()) < 0.8 * max_w * (1 - 1e-12) && std::abs(s.accel.x()) < 0.8 * max_a * (1 - 1e-12)) continue;
    bool inside = false;
    for (const auto& x : d.exclusions) inside = inside || x.Contains(s.t_ns);
    EXPECT_TRUE(inside) << "clipped sample at " << NsToSeconds(s.t_ns - t0_ns_) << " s not excluded";
  }
  ExpectWithinFourSigma(r);
}

// The same with the range given in imu.yaml (vical's key gyroscope_range), below the clipping.
TEST_F(DegenerateDataTest, ImuClippedAtTheRangeOfImuYaml) {
  Simulate();
  EditCsv("mav0/imu0/data.csv", [&](std::vector<std::string>* f) {
    for (int col = 1; col <= 3; ++col) {
      const double v = std::stod((*f)[col]);
      if (std::abs(v) > 0.7) (*f)[col] = v > 0 ? "0.7" : "-0.7";
    }
    return true;
  });
  std::ofstream(Dir() + "/imu.yaml", std::ios::app) << "gyroscope_range: 0.7\n";
  const CalibrationReport r = Calibrate();
  const std::string w = Warning(r, "the gyroscope is at its range limit (+-0.7 rad/s, from imu.yaml)");
  ASSERT_FALSE(w.empty()) << ::testing::PrintToString(r.warnings);
  ExpectWithinFourSigma(r);
}

// The recorder's clock steps back by 5 s at 40 s (4.995 s from the last IMU sample before), in the IMU and the camera files alike: the
// 40 s before the step are kept, the 20 s after it are not used.
TEST_F(DegenerateDataTest, ClockStepsBackMidRecording) {
  Simulate();
  const int64_t step_at = t0_ns_ + SecondsToNs(40), back = SecondsToNs(5);
  auto shift = [&](std::vector<std::string>* f) {
    const int64_t t = std::stoll((*f)[0]);
    if (t >= step_at) (*f)[0] = std::to_string(t - back);
    return true;
  };
  EditCsv("mav0/imu0/data.csv", shift);
  EditCsv("mav0/cam0/data.csv", shift);
  EditCsv("mav0/cam0/corners.csv", shift);
  Dataset d;
  const CalibrationReport r = Calibrate(&d);
  const std::string w = Warning(r, "imu0/data.csv: the timestamps step back (by 4.995 s at line 8002)");
  ASSERT_FALSE(w.empty()) << ::testing::PrintToString(r.warnings);
  EXPECT_THAT(w, HasSubstr("Kept: the part from line 2, stamps " + std::to_string(t0_ns_))) << w;
  EXPECT_THAT(w, HasSubstr("(20.00 s)")) << w;  // the part not used
  EXPECT_FALSE(Warning(r, "cam0/data.csv: the timestamps step back").empty());
  EXPECT_LT(d.imu.samples.back().t_ns, step_at);
  EXPECT_LT(d.cameras[0].frames.back().t_ns, step_at);
  ExpectWithinFourSigma(r);
}

// The rig rests from 20 s to 35 s. The trajectory is the scenario's sinusoids on a warped clock
// that stands still for 15 s (smooth transitions of 1 s), written as poses and fitted by the
// simulator's spline-trajectory path.
TEST_F(DegenerateDataTest, RigRestsForFifteenSeconds) {
  const TargetPtr target = registry_.CreateTarget(scenario_.target);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int i = 0; i < target->num_points(); ++i) centre += target->Point(i) / target->num_points();
  const SinusoidTrajectory motion(scenario_.trajectory, scenario_.T_cam_imu, centre);
  // Clock rate 1 outside, 0 inside [20, 35] s, with a C2 smoothstep over 1 s on either side.
  auto rate = [](double t) {
    auto smooth = [](double x) { return x <= 0 ? 0.0 : x >= 1 ? 1.0 : x * x * x * (10 - 15 * x + 6 * x * x); };
    return 1 - smooth(t - 19) + smooth(t - 35);
  };
  const std::string poses = (dir_.path() / "poses.csv").string();
  {
    std::ofstream out(poses);
    out.precision(12);
    out << "# t [s], p [m], q_xyzw\n";
    double tau = 0;
    const double dt = 0.005;
    for (double t = 0; t <= 62.0 + 1e-9; t += dt) {
      const Pose T = motion.T_target_imu(tau);
      const Eigen::Quaterniond q(T.R);
      out << t << "," << T.t.x() << "," << T.t.y() << "," << T.t.z() << "," << q.x() << "," << q.y() << "," << q.z()
          << "," << q.w() << "\n";
      tau += 0.5 * dt * (rate(t) + rate(t + dt));
    }
  }
  scenario_.trajectory.poses_csv = poses;
  scenario_.trajectory.spline_knots_per_second = 50;
  Simulate();
  Dataset d;
  const CalibrationReport r = Calibrate(&d);
  const std::string w = Warning(r, "the rig rests from");
  ASSERT_FALSE(w.empty()) << ::testing::PrintToString(r.warnings);
  ASSERT_EQ(d.exclusions.size(), 1u) << w;
  EXPECT_EQ(d.exclusions[0].kind, "rest");
  // The rest found lies within the still part, to the screening's block of 0.5 s.
  const double begin = NsToSeconds(d.exclusions[0].begin_ns - t0_ns_) - 1, end = NsToSeconds(d.exclusions[0].end_ns - t0_ns_) + 1;
  EXPECT_NEAR(begin, 20, 1.0) << w;
  EXPECT_NEAR(end, 35, 1.0) << w;
  ExpectWithinFourSigma(r);
}

// Real data as the second path: EuRoC imu_april with its gyroscope's busiest axis clipped at 80 % of
// its largest rate (EuRoC's values are quantised, so "stuck at the extreme" is tried on a real
// sensor's output), the range in imu.yaml. Without truth, the reference is the same recording
// unclipped with the same imu.yaml: screening then leaves out exactly the same stretches (every
// sample at or above 99 % of the range, +- 20 ms, in both), so wherever the clipped values could
// reach a factor or the initialisation, the two fits differ; where the exclusion holds they are the
// same to the last bit.
//
// Measured in session 11 (why the reference is not the full recording, as session 10 had it): the
// screened fit differs from the full recording's by 0.91 mm in x (4 sigma = 0.42 mm), 0.027 and
// 0.023 deg about x and y (4 sigma 0.014, 0.015) and 37 us in the offset (4 sigma 28 us), and the
// unclipped recording with the same stretches left out differs from it by the same amounts (0.84
// mm, 0.026 and 0.023 deg, 34 us). So nothing of the clipping leaks: leaving out EuRoC's 1.3 s of
// fastest rotation moves the real-data estimate by about 8 of its sigmas — the model does not fit
// EuRoC to its noise (39 % of the corner residual is systematic), and its sigmas understate how far
// a subset of the recording may move the estimate.
TEST_F(DegenerateDataTest, EuRocClippedGyroscopeLeavesNoTraceBeyondItsExclusions) {
  const std::string euroc = std::string(VICAL_SHARED_DATA) + "/euroc-imu-april";
  if (!fs::exists(euroc + "/mav0/cam0/corners.csv"))
    GTEST_SKIP() << "real data not found at " << euroc << " (../shared/data next to the source tree); skipping";
  fs::copy(euroc, Dir(), fs::copy_options::recursive);
  int axis = 0;
  double max_w[3] = {0, 0, 0};
  EditCsv("mav0/imu0/data.csv", [&](std::vector<std::string>* f) {
    for (int k = 0; k < 3; ++k) max_w[k] = std::max(max_w[k], std::abs(std::stod((*f)[1 + k])));
    return true;
  });
  for (int k = 1; k < 3; ++k)
    if (max_w[k] > max_w[axis]) axis = k;
  const double limit = 0.8 * max_w[axis];
  // The range a little above the clip value: 99 % of it (screening's saturation_fraction) lies
  // below the clipped samples, whatever the rounding.
  char range[64];
  std::snprintf(range, sizeof range, "\ngyroscope_range: %.17g\n", limit / 0.995);
  std::ofstream(Dir() + "/imu.yaml", std::ios::app) << range;
  Dataset unclipped_data, clipped_data;
  const CalibrationReport unclipped = Calibrate(&unclipped_data);
  EditCsv("mav0/imu0/data.csv", [&](std::vector<std::string>* f) {
    const double v = std::stod((*f)[1 + axis]);
    if (std::abs(v) > limit) (*f)[1 + axis] = (v > 0 ? "" : "-") + std::to_string(limit);
    return true;
  });
  const CalibrationReport clipped = Calibrate(&clipped_data);
  ASSERT_FALSE(Warning(clipped, "the gyroscope is at its range limit").empty())
      << ::testing::PrintToString(clipped.warnings);
  ASSERT_TRUE(clipped.solver.converged && unclipped.solver.converged);
  // The same stretches left out...
  ASSERT_EQ(clipped_data.exclusions.size(), unclipped_data.exclusions.size());
  ASSERT_GE(clipped_data.exclusions.size(), 3u);
  for (size_t i = 0; i < clipped_data.exclusions.size(); ++i) {
    EXPECT_EQ(clipped_data.exclusions[i].begin_ns, unclipped_data.exclusions[i].begin_ns) << i;
    EXPECT_EQ(clipped_data.exclusions[i].end_ns, unclipped_data.exclusions[i].end_ns) << i;
  }
  // ...and nothing of the clipped values in the estimate.
  EXPECT_EQ(clipped.solver.final_cost, unclipped.solver.final_cost);
  EXPECT_TRUE(clipped.T_cam_imu.Matrix() == unclipped.T_cam_imu.Matrix())
      << clipped.T_cam_imu.Matrix() << "\n" << unclipped.T_cam_imu.Matrix();
  EXPECT_EQ(clipped.timeshift_cam_imu_s, unclipped.timeshift_cam_imu_s);
}

}  // namespace
}  // namespace vical

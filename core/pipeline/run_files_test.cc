#include "core/pipeline/run_files.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/pipeline/compare.h"
#include "core/pipeline/discovery_report.h"
#include "core/pipeline/frame_ledger.h"
#include "core/util/error.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

CalibrationReport Fit(const std::string& model, double cost) {
  CalibrationReport r;
  r.imu_model = model;
  r.camera_error = "corner";
  r.effects = {"time-offset"};
  r.T_cam_imu = Pose::FromMatrix((Eigen::Matrix4d() << 0.0148655429818, 0.999557249008, -0.0257744366974,
                                  0.0652229611112, -0.999880929698, 0.0149672133247, 0.00375618835797,
                                  -0.0207064402103, 0.00414029679422, 0.025715529948, 0.999660727178,
                                  -0.00805460662625, 0, 0, 0, 1)
                                     .finished());
  r.timeshift_cam_imu_s = -9.7e-5;
  r.sigma_translation_m = {1.1e-4, 2.2e-4, 3.3e-4};
  r.sigma_rotation_rad = {1e-4, 2e-4, NAN};
  r.sigma_timeshift_s = 4.5e-6;
  r.parameters.push_back({"timeshift_cam_imu", Eigen::VectorXd::Constant(1, -9.7e-5),
                          Eigen::VectorXd::Constant(1, 4.5e-6), "s"});
  r.residuals["reprojection"] = {1000, 2000, 0.4071234567891234, 0.35, 1.02};
  r.residuals["gyroscope"] = {14000, 42000, 0.00779, 0.007, 0.98};
  r.solver.final_cost = cost;
  r.solver.converged = true;
  r.total_wall_s = 4.25;
  return r;
}

TEST(RunFiles, ComparisonReadsBackWhatTheWriterWroteExactly) {
  testing::TempDir dir;
  ModelComparison c;
  c.rows.push_back({"basic", Fit("basic", 1234.5), 58809, 581132, 2469.0, 0, 1.1, 2.2});
  c.rows.push_back({"intrinsic", Fit("intrinsic", 1000.25), 58830, 581132, 1.5, 3, 3.3, 4.4});
  c.rows[1].report.effects.push_back("gyro-scale-misalignment");
  const std::string path = (dir.path() / "comparison.json").string();
  WriteComparisonJson(c, path);
  const ComparisonFile f = ReadComparisonJson(path);
  ASSERT_EQ(f.models.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const ComparedFit& m = f.models[i];
    const ModelComparisonRow& row = c.rows[i];
    EXPECT_EQ(m.imu_model, row.imu_model);
    EXPECT_EQ(m.camera_error, "corner");
    EXPECT_EQ(m.effects, row.report.effects);
    EXPECT_EQ(m.final_cost, row.report.solver.final_cost);
    EXPECT_TRUE(m.converged);
    EXPECT_EQ(m.reprojection_px_rms, 0.4071234567891234);
    EXPECT_EQ(m.gyro_rad_s_rms, 0.00779);
    EXPECT_TRUE(std::isnan(m.accel_m_s2_rms));  // no accelerometer residuals: null
    EXPECT_EQ(m.num_parameters, row.num_parameters);
    EXPECT_EQ(m.num_measurements, row.num_measurements);
    EXPECT_EQ(m.neg2_log_likelihood, row.neg2_log_likelihood);
    EXPECT_EQ(m.aic, row.aic);
    EXPECT_EQ(m.bic, row.bic);
    EXPECT_EQ(m.T_cam_imu, row.report.T_cam_imu.Matrix());
    EXPECT_EQ(m.timeshift_cam_imu_s, row.report.timeshift_cam_imu_s);
    EXPECT_EQ(m.sigma_translation_m, row.report.sigma_translation_m);
    EXPECT_TRUE(std::isnan(m.sigma_rotation_rad.z()));
    EXPECT_EQ(m.sigma_timeshift_s, row.report.sigma_timeshift_s);
    ASSERT_EQ(m.parameters.size(), 1u);
    EXPECT_EQ(m.parameters[0].value, row.report.parameters[0].value);
    EXPECT_EQ(m.wall_s, 4.25);
  }
}

DiscoveryResult TwoSteps() {
  DiscoveryResult r;
  DiscoveryStep s1;
  s1.model.imu_model = "basic";
  s1.model.camera_error = "corner";
  s1.model.effects = {"time-offset"};
  s1.model.cost = 5000.5;
  s1.model.bic = 12000.25;
  s1.model.num_parameters = 100;
  s1.model.residuals["accelerometer"] = {10, 30, 0.0123, 0.01, 1.7};
  s1.model.timeshift_cam_imu_s = 1e-3;
  s1.model.sigma_timeshift_s = 2e-6;
  ScoreTestResult c1;
  c1.effect = "accel-axis-displacement";
  c1.statistic = 812.5;
  c1.dof = 6;
  c1.log10_p = -170.25;
  c1.log10_p_adjusted = -169.5;
  c1.predicted_gain = 406.25;
  ScoreTestResult c2 = c1;
  c2.effect = "g-sensitivity";
  c2.statistic = 3.5, c2.dof = 9, c2.log10_p = -0.1, c2.log10_p_adjusted = 0, c2.predicted_gain = 1.75;
  s1.candidates = {c1, c2};
  s1.accepted = "accel-axis-displacement";
  s1.decision = "accepted";
  s1.has_gain = true;
  s1.after = s1.model;
  s1.after.residuals["accelerometer"].rms = 0.009;
  s1.delta_cost = -400.5;
  s1.delta_bic = -700.75;
  DiscoveryStep s2;
  s2.model = s1.after;
  s2.model.imu_model = "size-effect";
  s2.decision = "no candidate is significant";
  r.steps = {s1, s2};
  r.causes = {"accel-axis-displacement"};
  r.unexplained.push_back({});
  r.unexplained[0].sensor = "gyroscope";
  r.unexplained[0].signature = "a tone at 12 Hz";
  r.unexplained[0].log10_p = -9.5;
  r.wall_s = 12.5;
  return r;
}

TEST(RunFiles, DiscoveryReadsBackWhatTheWriterWroteExactly) {
  testing::TempDir dir;
  const DiscoveryResult r = TwoSteps();
  const std::string path = (dir.path() / "discovery.json").string();
  WriteDiscoveryJson(r, path);
  const DiscoveryFile f = ReadDiscoveryJson(path);
  ASSERT_EQ(f.steps.size(), 2u);
  const DiscoveryFileStep& s = f.steps[0];
  EXPECT_EQ(s.imu_model, "basic");
  EXPECT_EQ(s.effects, r.steps[0].model.effects);
  EXPECT_EQ(s.cost, 5000.5);
  EXPECT_EQ(s.bic, 12000.25);
  EXPECT_EQ(s.num_parameters, 100);
  EXPECT_EQ(s.residuals.at("accel_m_s2_rms"), 0.0123);
  EXPECT_EQ(s.timeshift_cam_imu_s, 1e-3);
  EXPECT_EQ(s.sigma_timeshift_s, 2e-6);
  ASSERT_EQ(s.candidates.size(), 2u);
  EXPECT_EQ(s.candidates[0].effect, "accel-axis-displacement");
  EXPECT_EQ(s.candidates[0].statistic, 812.5);
  EXPECT_EQ(s.candidates[0].dof, 6);
  EXPECT_EQ(s.candidates[0].log10_p, -170.25);
  EXPECT_EQ(s.candidates[0].log10_p_adjusted, -169.5);
  EXPECT_EQ(s.candidates[0].predicted_gain, 406.25);
  EXPECT_EQ(s.candidates[1].dof, 9);
  EXPECT_EQ(s.accepted, "accel-axis-displacement");
  EXPECT_TRUE(s.has_gain);
  EXPECT_EQ(s.delta_cost, -400.5);
  EXPECT_EQ(s.delta_bic, -700.75);
  EXPECT_EQ(s.rms_after.at("accel_m_s2_rms"), 0.009);
  EXPECT_EQ(f.steps[1].imu_model, "size-effect");
  EXPECT_TRUE(f.steps[1].accepted.empty());
  EXPECT_FALSE(f.steps[1].has_gain);
  EXPECT_EQ(f.steps[1].decision, "no candidate is significant");
  EXPECT_EQ(f.causes, r.causes);
  ASSERT_EQ(f.unexplained.size(), 1u);
  EXPECT_EQ(f.unexplained[0].signature, "a tone at 12 Hz");
  EXPECT_EQ(f.wall_s, 12.5);
}

// A damaged file is refused naming the file and the value's JSON pointer.
TEST(RunFiles, BadFilesNameTheFileAndTheKey) {
  testing::TempDir dir;
  const std::string path = (dir.path() / "discovery.json").string();
  WriteDiscoveryJson(TwoSteps(), path);
  std::ifstream in(path);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto expect_error = [&](const std::string& text, const std::string& key, bool comparison) {
    const std::string bad = (dir.path() / "bad.json").string();
    std::ofstream(bad) << text;
    try {
      if (comparison) ReadComparisonJson(bad);
      else ReadDiscoveryJson(bad);
      ADD_FAILURE() << "accepted: " << key;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  expect_error(good.substr(0, good.size() / 2), "not valid JSON", false);
  std::string s = good;
  s.replace(s.find("\"dof\": 6"), 8, "\"dof\": \"6\"");
  expect_error(s, "/steps/0/candidates/0/dof", false);
  expect_error("{\"steps\": []}", "/causes", false);
  expect_error("{\"models\": [{\"imu_model\": \"basic\"}]}", "/models/0/effects", true);
  expect_error("[]", "expected an object", true);
}

TEST(RunFiles, FrameLedgerReadsBackWhatTheWriterWrote) {
  testing::TempDir dir;
  FrameLedger l;
  l.camera = "cam0";
  l.sigma_px = 0.5;
  l.images = 10, l.images_without_target = 2;
  FrameRecord used;
  used.t_ns = 1403636580863555584LL;
  used.corners = 2;
  used.used = true;
  used.reprojection_px_rms = 0.4071234567891234;
  used.has_pose = true;
  used.T_target_imu = Pose(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                           Eigen::Vector3d(0.1, -0.2, 0.9));
  FrameRecord unused;
  unused.t_ns = used.t_ns + 50000000;
  unused.corners = 6;
  unused.reason = "too few corners";
  l.frames = {used, unused};
  l.corners = {{used.t_ns, 3, 100.25, 200.5, 0.125, -0.25}, {used.t_ns, 4, 110.75, 201.5, -0.5, 0.0625}};
  WriteFrameLedger(l, dir.path().string());
  const FrameLedger r = ReadFrameLedger(dir.path().string(), true);
  EXPECT_EQ(r.camera, "cam0");
  EXPECT_EQ(r.images_without_target, 2);
  ASSERT_EQ(r.frames.size(), 2u);
  EXPECT_EQ(r.frames[0].t_ns, used.t_ns);
  EXPECT_TRUE(r.frames[0].used);
  EXPECT_EQ(r.frames[0].reprojection_px_rms, used.reprojection_px_rms);
  ASSERT_TRUE(r.frames[0].has_pose);
  EXPECT_LT((r.frames[0].T_target_imu.R - used.T_target_imu.R).norm(), 1e-12);
  EXPECT_EQ(r.frames[0].T_target_imu.t, used.T_target_imu.t);
  EXPECT_FALSE(r.frames[1].has_pose);
  EXPECT_EQ(r.frames[1].reason, "too few corners");
  ASSERT_EQ(r.corners.size(), 2u);
  EXPECT_EQ(r.corners[1].point_id, 4);
  EXPECT_EQ(r.corners[1].u, 110.75);
  EXPECT_EQ(r.corners[1].dv, 0.0625);
  EXPECT_TRUE(ReadFrameLedger(dir.path().string()).corners.empty());
  std::ofstream((dir.path() / "corner-residuals.csv").string(), std::ios::app) << "1,2,3\n";
  try {
    ReadFrameLedger(dir.path().string(), true);
    ADD_FAILURE() << "accepted a short line";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("corner-residuals.csv:4"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vical

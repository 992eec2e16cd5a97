#include "core/pipeline/results_reader.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/util/error.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

CalibrationReport SomeReport() {
  CalibrationReport r;
  r.dataset = "/data/rig";
  r.camera = "cam0";
  r.imu_model = "intrinsic";
  r.camera_error = "corner";
  r.effects = {"time-offset", "accel-scale-misalignment"};
  r.T_cam_imu = Pose::FromMatrix((Eigen::Matrix4d() << 0.0148655429818, 0.999557249008, -0.0257744366974,
                                  0.0652229611112, -0.999880929698, 0.0149672133247, 0.00375618835797,
                                  -0.0207064402103, 0.00414029679422, 0.025715529948, 0.999660727178,
                                  -0.00805460662625, 0, 0, 0, 1)
                                     .finished());
  r.timeshift_cam_imu_s = -9.7e-5;
  r.sigma_translation_m = {1.1e-4, 2.2e-4, 3.3e-4};
  r.sigma_rotation_rad = {1e-4, 2e-4, NAN};  // a sigma the covariance could not give: null
  r.sigma_timeshift_s = 4.5e-6;
  r.gravity_target = {0.1, -9.80, 0.3};
  r.intrinsics.M_a(1, 0) = 1.5e-3;
  r.intrinsics.r_y = {0.001, -0.002, 0.003};
  r.intrinsics.A(2, 1) = 7e-4;
  r.parameters.push_back({"timeshift_cam_imu", Eigen::VectorXd::Constant(1, -9.7e-5),
                          Eigen::VectorXd::Constant(1, 4.5e-6), "s"});
  r.parameters.push_back({"T_cam_imu.translation", Eigen::Vector3d(0.065, -0.021, -0.008),
                          Eigen::Vector3d(1.1e-4, 2.2e-4, 3.3e-4), "m"});
  r.residuals["reprojection"] = {1000, 2000, 0.4071234567891234, 0.35, 1.02};
  r.residuals["gyroscope"] = {14000, 42000, 0.00779, 0.007, 0.98};
  r.solver.iterations = 17;
  r.solver.initial_cost = 1.5e7;
  r.solver.final_cost = 123456.789;
  r.solver.wall_s = 3.25;
  r.solver.converged = true;
  r.frames_total = 1439, r.frames_used = 1400, r.imu_samples_used = 14374;
  r.warnings = {"a warning with \"quotes\" and a\nnewline"};
  return r;
}

TEST(ResultsReader, ReadsBackWhatTheWriterWroteExactly) {
  testing::TempDir dir;
  const CalibrationReport r = SomeReport();
  const std::string path = (dir.path() / "results.json").string();
  WriteResultsJson(r, path);
  const ResultsFile f = ReadResultsJson(path);
  EXPECT_TRUE(f.valid);
  EXPECT_TRUE(f.has_calibration);
  EXPECT_EQ(f.dataset, r.dataset);
  EXPECT_EQ(f.imu_model, r.imu_model);
  EXPECT_EQ(f.camera_error, r.camera_error);
  EXPECT_EQ(f.effects, r.effects);
  // %.17g round-trips every double.
  EXPECT_EQ(f.T_cam_imu, r.T_cam_imu.Matrix());
  EXPECT_EQ(f.timeshift_cam_imu_s, r.timeshift_cam_imu_s);
  EXPECT_EQ(f.sigma_translation_m, r.sigma_translation_m);
  EXPECT_EQ(f.sigma_rotation_rad.head<2>(), r.sigma_rotation_rad.head<2>());
  EXPECT_TRUE(std::isnan(f.sigma_rotation_rad.z()));
  EXPECT_EQ(f.sigma_timeshift_s, r.sigma_timeshift_s);
  EXPECT_EQ(f.gravity_target, r.gravity_target);
  EXPECT_EQ(f.intrinsics.M_a, r.intrinsics.M_a);
  EXPECT_EQ(f.intrinsics.r_y, r.intrinsics.r_y);
  EXPECT_EQ(f.intrinsics.A, r.intrinsics.A);
  ASSERT_EQ(f.parameters.size(), 2u);
  EXPECT_EQ(f.parameters[1].name, "T_cam_imu.translation");
  EXPECT_EQ(f.parameters[1].value, r.parameters[1].value);
  EXPECT_EQ(f.parameters[1].sigma, r.parameters[1].sigma);
  EXPECT_EQ(f.parameters[1].unit, "m");
  EXPECT_EQ(f.residuals.at("reprojection_px_rms"), 0.4071234567891234);
  EXPECT_EQ(f.residuals.at("gyro_rad_s_rms"), 0.00779);
  EXPECT_EQ(f.solver_iterations, 17);
  EXPECT_EQ(f.solver_final_cost, 123456.789);
  EXPECT_TRUE(f.solver_converged);
  EXPECT_EQ(f.frames_used, 1400);
  EXPECT_EQ(f.imu_samples_used, 14374);
  EXPECT_EQ(f.warnings, r.warnings);
}

TEST(ResultsReader, ReadsAFailedRun) {
  testing::TempDir dir;
  WriteFailedResultsJson("/data/rig", "no frame sees the target", dir.path().string());
  const ResultsFile f = ReadResultsJson((dir.path() / "results.json").string());
  EXPECT_FALSE(f.valid);
  EXPECT_FALSE(f.has_calibration);
  EXPECT_EQ(f.invalid_reasons, std::vector<std::string>{"no frame sees the target"});
  EXPECT_EQ(f.dataset, "/data/rig");
}

// Each damage is refused with an error naming the file and the key.
TEST(ResultsReader, BadFilesNameTheFileAndTheKey) {
  testing::TempDir dir;
  const std::string path = (dir.path() / "results.json").string();
  WriteResultsJson(SomeReport(), path);
  std::ifstream in(path);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto expect_error = [&](const std::string& text, const std::string& key) {
    const std::string bad_path = (dir.path() / "bad.json").string();
    std::ofstream(bad_path) << text;
    try {
      ReadResultsJson(bad_path);
      ADD_FAILURE() << "accepted: " << key;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(bad_path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  expect_error(good.substr(0, good.size() / 2), "not valid JSON");
  expect_error(replaced("\"timeshift_cam_imu\":", "\"timeshift_cam_imu_typo\":"), "/timeshift_cam_imu");
  expect_error(replaced("\"iterations\": 17", "\"iterations\": \"17\""), "/solver/iterations");
  expect_error(replaced("\"camera\": \"cam0\"", "\"camera\": 0"), "/camera");
  expect_error(replaced("0.0148655429818", "0.5"), "/T_cam_imu");
  expect_error(std::string(100, '[') + std::string(100, ']'), "nested deeper");
  expect_error("[]", "/: expected an object");
}

}  // namespace
}  // namespace vical

// The fleet table on batch folders written here: a fleet whose rigs scatter by their sigmas, one
// rig with a wrong extrinsic translation, one rotated, one failed; causes most rigs share.
#include "core/pipeline/fleet.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "core/util/error.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

void WriteRig(const fs::path& out, const std::string& name, const std::string& status, const Eigen::Vector3d& t,
              const Eigen::Quaterniond& q, const std::vector<std::string>& causes) {
  const fs::path d = out / name;
  fs::create_directories(d);
  std::ofstream(d / "status.json") << json{{"name", name}, {"path", "/data/" + name}, {"status", status},
                                           {"error", status == "ok" ? "" : "data/x/camchain.yaml:2: bad"},
                                           {"exit_code", status == "ok" ? 0 : 1}, {"wall_s", 1.5}}.dump();
  if (status != "ok") return;
  json r;
  r["parameters"] = json::array(
      {{{"name", "T_cam_imu.translation"}, {"value", {t.x(), t.y(), t.z()}}, {"sigma", {3e-4, 3e-4, 3e-4}}, {"unit", "m"}},
       {{"name", "T_cam_imu.rotation"}, {"value", {q.x(), q.y(), q.z(), q.w()}}, {"sigma", {2e-4, 2e-4, 2e-4}}, {"unit", "rad"}},
       {{"name", "gravity_target"}, {"value", {0, 9.81, 0}}, {"sigma", {1e-3, 1e-6, 1e-3}}}});
  r["timing_s"] = {{"total", name.size() * 1.0}};  // differs from run to run
  r["solver"] = {{"iterations", 5}, {"wall_s", 2.5}};
  std::ofstream(d / "results.json") << r.dump();
  if (!causes.empty()) std::ofstream(d / "discovery.json") << json{{"causes", causes}}.dump();
}

TEST(Fleet, FlagsTheRigsOffTheFleetWithTheParameterNamedAndFindsSharedCauses) {
  testing::TempDir dir;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Quaterniond q0(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()));
  for (int k = 0; k < 10; ++k) {
    Eigen::Vector3d t(0.10 + 3e-4 * n(rng), -0.015 + 3e-4 * n(rng), -0.010 + 3e-4 * n(rng));
    Eigen::Quaterniond q = q0 * Eigen::Quaterniond(Eigen::AngleAxisd(2e-4 * n(rng), Eigen::Vector3d::UnitX()));
    if (k == 3) t.y() += 0.006;  // a wrong extrinsic: 6 mm off
    if (k == 6) q = Eigen::Quaterniond(Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitY())) * q;  // 1.1 deg off
    std::vector<std::string> causes = {"time-offset"};
    if (k < 7) causes.push_back("accel-axis-displacement");  // 7 of 9 that ran
    if (k == 5) causes.push_back("g-sensitivity");
    WriteRig(dir.path(), "rig-" + std::to_string(k), k == 8 ? "failed" : "ok", t, q, causes);
  }
  const FleetSummary s = MergeFleet(dir.path().string());
  EXPECT_EQ(s.rigs, 10);
  EXPECT_EQ(s.failed, 1);
  const json f = json::parse(std::ifstream(dir.path() / "fleet.json"));
  ASSERT_EQ(f["rigs"].size(), 10u);
  for (const auto& r : f["rigs"]) {
    const std::string name = r["name"];
    std::vector<std::string> flagged;
    for (const auto& fl : r["flags"]) flagged.push_back(fl["parameter"]);
    if (name == "rig-3") EXPECT_THAT(flagged, ::testing::ElementsAre("T_cam_imu.translation[1]")) << r.dump();
    else if (name == "rig-6") EXPECT_THAT(flagged, ::testing::ElementsAre("T_cam_imu.rotation[1]")) << r.dump();
    else EXPECT_TRUE(flagged.empty()) << r.dump();
    if (name == "rig-8") EXPECT_THAT(r["error"].get<std::string>(), ::testing::HasSubstr("camchain.yaml:2"));
    EXPECT_FALSE(r["results"].contains("timing_s"));
  }
  EXPECT_EQ(f["shared_causes"], json({"accel-axis-displacement", "time-offset"}));
  EXPECT_FALSE(f["fleet"].contains("gravity_target"));
  // The fleet's spread is the rigs' scatter (3e-4 m), not moved by the one 6 mm off.
  EXPECT_NEAR(f["fleet"]["T_cam_imu.translation"]["spread"][1].get<double>(), 3e-4, 1.5e-4);
  std::ifstream csv(dir.path() / "fleet.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_THAT(header, ::testing::HasSubstr("T_cam_imu.translation[1],T_cam_imu.translation[1]_sigma"));

  // The table is a function of the folders: merged again it is the same, byte for byte.
  std::ifstream a(dir.path() / "fleet.json");
  const std::string first((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
  MergeFleet(dir.path().string());
  std::ifstream b(dir.path() / "fleet.json");
  EXPECT_EQ(first, std::string((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>()));
}

TEST(Fleet, AFolderWithoutBatchResultsIsNamed) {
  testing::TempDir dir;
  try {
    MergeFleet(dir.path().string());
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("no dataset folders"));
  }
}

}  // namespace
}  // namespace vical

// Harnesses for the files the workbench opens besides results.json: comparison.json,
// discovery.json, a frame ledger (frames.json), imu-residuals.csv and coverage.json.
#include <cmath>
#include <filesystem>

#include "core/pipeline/frame_ledger.h"
#include "core/pipeline/imu_residuals.h"
#include "core/pipeline/run_files.h"
#include "fuzz/harness.h"

namespace vical::fuzz {

void ComparisonJson(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("comparison.json", data, size);
  ComparisonFile f;
  if (!ExpectCleanError([&] { f = ReadComparisonJson(path); }, {path})) return;
  for (const ComparedFit& m : f.models) {
    if (!m.T_cam_imu.allFinite()) Defect("a non-finite T_cam_imu was accepted");
    for (const auto& p : m.parameters)
      if (p.name.empty()) Defect("a parameter without a name was accepted");
  }
}

void DiscoveryJson(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("discovery.json", data, size);
  DiscoveryFile f;
  if (!ExpectCleanError([&] { f = ReadDiscoveryJson(path); }, {path})) return;
  for (const DiscoveryFileStep& s : f.steps)
    if (!s.T_cam_imu.allFinite()) Defect("a non-finite T_cam_imu was accepted");
}

void FrameLedgerJson(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("frames.json", data, size);
  FrameLedger l;
  const std::string dir = std::filesystem::path(path).parent_path().string();
  if (!ExpectCleanError([&] { l = ReadFrameLedger(dir); }, {path})) return;
  for (const FrameRecord& f : l.frames)
    if (f.has_pose && (!f.T_target_imu.R.allFinite() || !f.T_target_imu.t.allFinite()))
      Defect("a non-finite frame pose was accepted");
}

void ImuResidualsCsv(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("imu-residuals.csv", data, size);
  std::vector<ImuResidualSeries> s;
  if (!ExpectCleanError([&] { s = ReadImuResiduals(path); }, {path})) return;
  for (const auto& x : s)
    if (x.t_s.size() != x.residual.size()) Defect("a series with times and residuals of different lengths was accepted");
}

void CoverageJson(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("coverage.json", data, size);
  CoverageFile f;
  if (!ExpectCleanError([&] { f = ReadCoverageJson(path); }, {path})) return;
  for (const CameraCoverage& c : f.cameras) {
    if (static_cast<size_t>(c.heat_cols) * static_cast<size_t>(c.heat_rows) != c.heat.size())
      Defect("a heat map whose counts do not fill cols x rows was accepted");
    for (int n : c.heat)
      if (n < 0) Defect("a negative heat-map count was accepted");
    CoveragePlots(c);  // what the coverage panel draws of it
  }
}

}  // namespace vical::fuzz

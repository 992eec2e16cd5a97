// Harnesses for the text formats: the ASL CSV files, Kalibr's YAML files and profiles.
#include <cmath>
#include <set>

#include "core/io/kalibr_yaml.h"
#include "core/pipeline/batch.h"
#include "core/pipeline/profile.h"
#include "fuzz/harness.h"
#include "fuzz/harnesses/registry.h"
#include "plugins/data_sources/asl/asl_data_source.h"
#include "plugins/data_sources/kalibr_rig.h"

namespace vical::fuzz {

void AslImuCsv(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("imu0/data.csv", data, size);
  std::vector<ImuSample> samples;
  if (!ExpectCleanError([&] { samples = ReadAslImuCsv(path); }, {path})) return;
  // What the reader promises: samples, strictly increasing in time, finite values.
  if (samples.empty()) Defect("ReadAslImuCsv returned no samples without an error");
  for (size_t k = 0; k < samples.size(); ++k) {
    if (k > 0 && samples[k].t_ns <= samples[k - 1].t_ns) Defect("IMU samples not strictly increasing in time");
    if (!samples[k].gyro.allFinite() || !samples[k].accel.allFinite()) Defect("an IMU sample is not finite");
  }
}

void AslImageListCsv(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("cam0/data.csv", data, size);
  std::vector<AslImage> list;
  if (!ExpectCleanError([&] { list = ReadAslImageList(path); }, {path})) return;
  for (size_t k = 1; k < list.size(); ++k)
    if (list[k].t_ns <= list[k - 1].t_ns) Defect("image list not strictly increasing in time");
}

void AslCornersCsv(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("cam0/corners.csv", data, size);
  const Target& target = *FuzzAprilgrid();
  std::vector<CameraFrame> frames;
  // No data.csv beside it: the frames are those of corners.csv.
  if (!ExpectCleanError([&] { frames = ReadAslCameraFrames(ScratchDir() / "cam0/absent.csv", path, target); }, {path}))
    return;
  for (size_t k = 0; k < frames.size(); ++k) {
    if (k > 0 && frames[k].t_ns <= frames[k - 1].t_ns) Defect("frames not strictly increasing in time");
    for (const auto& c : frames[k].corners) {
      if (!target.HasPoint(c.point_id)) Defect("a corner id outside the target was accepted");
      if (!c.uv.allFinite()) Defect("a corner position is not finite");
    }
  }
}

void KalibrCamchainYaml(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("camchain.yaml", data, size);
  KalibrRig rig;
  rig.camchain_path = path;
  ExpectCleanError(
      [&] {
        rig.cameras = ReadKalibrCamchain(path);
        for (const KalibrCamera& kc : rig.cameras) {
          const CameraStream cam = MakeCameraStream(rig, kc, FuzzRegistry());
          if (kc.T_cam_imu && !kc.T_cam_imu->allFinite()) Defect("a non-finite T_cam_imu was accepted");
        }
      },
      {path});
}

void KalibrImuYaml(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("imu.yaml", data, size);
  KalibrImu imu;
  if (!ExpectCleanError([&] { imu = ReadKalibrImu(path); }, {path})) return;
  const ImuNoise& n = imu.noise;
  for (double v : {n.gyroscope_noise_density, n.accelerometer_noise_density, n.gyroscope_random_walk,
                   n.accelerometer_random_walk, n.update_rate})
    if (!(std::isfinite(v) && v > 0)) Defect("a noise density or rate that is not finite and positive was accepted");
}

void KalibrTargetYaml(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("target.yaml", data, size);
  ExpectCleanError(
      [&] {
        const TargetPtr target = FuzzRegistry().CreateTarget(ReadKalibrTarget(path));
        if (target->num_points() <= 0) Defect("a target without points was accepted");
        for (int id = 0; id < target->num_points(); ++id)
          if (!target->Point(id).allFinite()) Defect("a target point is not finite");
      },
      {path});
}

void ProfileYaml(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("profile.yaml", data, size);
  Profile profile;
  if (!ExpectCleanError([&] { profile = LoadProfile(path); }, {path})) return;
  // The effective YAML of an accepted profile is itself a valid profile with the same effect.
  const std::string effective = ProfileToYaml(profile);
  const std::string again_path = WriteScratch("effective.yaml", effective);
  Profile again;
  if (!ExpectCleanError([&] { again = LoadProfile(again_path); }, {again_path}))
    Defect("the effective YAML of an accepted profile is refused:\n" + effective);
  const std::string twice = ProfileToYaml(again);
  if (twice != effective) {
    size_t at = 0;
    while (at < twice.size() && at < effective.size() && twice[at] == effective[at]) ++at;
    const size_t line_start = effective.rfind('\n', at) == std::string::npos ? 0 : effective.rfind('\n', at) + 1;
    Defect("a profile's effective YAML does not read back to itself; from byte " + std::to_string(at) +
           ":\n  once:  " + effective.substr(line_start, 160) + "\n  twice: " + twice.substr(line_start, 160));
  }
}

void BatchManifestYaml(const uint8_t* data, size_t size) {
  const std::string path = WriteScratch("batch/fleet.yaml", data, size);
  BatchManifest m;
  if (!ExpectCleanError([&] { m = LoadBatchManifest(path); }, {path})) return;
  // What the batch relies on: a known run, datasets with unique names that make plain folder names.
  if (m.run != "calibrate" && m.run != "compare" && m.run != "discover") Defect("an unknown run was accepted: " + m.run);
  if (m.datasets.empty()) Defect("a manifest without datasets was accepted");
  std::set<std::string> names;
  for (const BatchDataset& d : m.datasets) {
    if (d.name.empty() || d.name[0] == '.' || d.name.find('/') != std::string::npos)
      Defect("a dataset name that is no plain folder name was accepted: '" + d.name + "'");
    if (!names.insert(d.name).second) Defect("two datasets named '" + d.name + "' were accepted");
  }
}

}  // namespace vical::fuzz

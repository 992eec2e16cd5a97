#include "fuzz/harness.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <typeinfo>

#include "core/util/error.h"

namespace vical::fuzz {
namespace fs = std::filesystem;

// Defined in the harness files.
void AslImuCsv(const uint8_t* data, size_t size);
void AslImageListCsv(const uint8_t* data, size_t size);
void AslCornersCsv(const uint8_t* data, size_t size);
void KalibrCamchainYaml(const uint8_t* data, size_t size);
void KalibrImuYaml(const uint8_t* data, size_t size);
void KalibrTargetYaml(const uint8_t* data, size_t size);
void ProfileYaml(const uint8_t* data, size_t size);
void BatchManifestYaml(const uint8_t* data, size_t size);
void ResultsJson(const uint8_t* data, size_t size);
void PlotsJson(const uint8_t* data, size_t size);
void ComparisonJson(const uint8_t* data, size_t size);
void DiscoveryJson(const uint8_t* data, size_t size);
void CoverageJson(const uint8_t* data, size_t size);
void FrameLedgerJson(const uint8_t* data, size_t size);
void ImuResidualsCsv(const uint8_t* data, size_t size);
void ImageDetect(const uint8_t* data, size_t size);
void ImageDecode(const uint8_t* data, size_t size);
#if VICAL_FUZZ_LCM
void LcmLog(const uint8_t* data, size_t size);
void LcmMessage(const uint8_t* data, size_t size);
#endif
#if VICAL_FUZZ_ROSBAG
void RosBag(const uint8_t* data, size_t size);
#endif

const std::vector<Harness>& Harnesses() {
  static const std::vector<Harness> all = {
      {"asl_imu_csv", "ASL mav0/imu0/data.csv (ReadAslImuCsv)", AslImuCsv},
      {"asl_image_list_csv", "ASL mav0/camN/data.csv (ReadAslImageList)", AslImageListCsv},
      {"asl_corners_csv", "ASL mav0/camN/corners.csv (ReadAslCameraFrames)", AslCornersCsv},
      {"kalibr_camchain", "Kalibr camchain.yaml and the camera models made from it", KalibrCamchainYaml},
      {"kalibr_imu", "Kalibr imu.yaml (ReadKalibrImu)", KalibrImuYaml},
      {"kalibr_target", "Kalibr target.yaml and the target made from it", KalibrTargetYaml},
      {"profile", "vical profile YAML (LoadProfile, and its effective YAML read back)", ProfileYaml},
      {"batch_manifest", "vical batch manifest YAML (LoadBatchManifest)", BatchManifestYaml},
      {"results_json", "results.json as vical report and the workbench read it (ReadResultsJson)", ResultsJson},
      {"plots_json", "plots.json as vical report reads it, every accepted plot drawn (ReadPlotsJson, RenderSvg)", PlotsJson},
      {"comparison_json", "comparison.json as the workbench reads it (ReadComparisonJson)", ComparisonJson},
      {"discovery_json", "discovery.json as the workbench reads it (ReadDiscoveryJson)", DiscoveryJson},
      {"coverage_json", "coverage.json as the workbench reads it (ReadCoverageJson)", CoverageJson},
      {"frame_ledger", "a frame ledger frames.json (ReadFrameLedger)", FrameLedgerJson},
      {"imu_residuals", "imu-residuals.csv (ReadImuResiduals)", ImuResidualsCsv},
      {"image_detect", "an image file (PNG, JPEG, ...) decoded and detected (AprilGrid, checkerboard)", ImageDetect},
      {"image_decode", "encoded image bytes (PNG, JPEG, PGM/PPM) decoded by vical's codec in every mode", ImageDecode},
#if VICAL_FUZZ_LCM
      {"lcm_log", "an LCM log through the lcm-log data source", LcmLog},
      {"lcm_message", "one live LCM message (imu_t, corners_t, image_t, sensor_t) as ingest decodes it", LcmMessage},
#endif
#if VICAL_FUZZ_ROSBAG
      {"rosbag", "a ROS1 bag through the rosbag data source", RosBag},
#endif
  };
  return all;
}

const Harness* FindHarness(const std::string& name) {
  for (const Harness& h : Harnesses())
    if (name == h.name) return &h;
  return nullptr;
}

const fs::path& ScratchDir() {
  static const fs::path dir = [] {
    const fs::path base = fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    fs::path d = base / ("vical-fuzz-" + std::to_string(getpid()));
    fs::create_directories(d);
    // Removed at exit (libFuzzer exits through exit() at the end of a bounded run).
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(ScratchDir(), ec);
    });
    return d;
  }();
  return dir;
}

std::string WriteScratch(const std::string& name, const uint8_t* data, size_t size) {
  const fs::path p = ScratchDir() / name;
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) Defect("cannot write the scratch file " + p.string());
  return p.string();
}

std::string WriteScratch(const std::string& name, const std::string& text) {
  return WriteScratch(name, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

void Defect(const std::string& what) {
  std::fprintf(stderr, "\n==vical-fuzz== DEFECT: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

bool ExpectCleanError(const std::function<void()>& read, const std::vector<std::string>& paths) {
  try {
    read();
    return true;
  } catch (const Stopped& e) {
    Defect(std::string("a reader reported a stop nobody requested: ") + e.what());
  } catch (const Error& e) {
    const std::string message = e.what();
    for (const std::string& p : paths)
      if (message.find(p) != std::string::npos) return false;
    Defect("the error does not name the file it is about: " + message);
  } catch (const std::exception& e) {
    Defect(std::string("an exception other than vical::Error escaped (") + typeid(e).name() + "): " + e.what());
  } catch (...) {
    Defect("a non-standard exception escaped");
  }
}

const char* const kCamchainYaml = R"(cam0:
  camera_model: pinhole
  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  distortion_model: radtan
  intrinsics: [458.654, 457.296, 367.215, 248.375]
  resolution: [752, 480]
  rostopic: /cam0/image_raw
)";

const char* const kImuYaml = R"(rostopic: /imu0
update_rate: 200.0
accelerometer_noise_density: 2.0e-3
accelerometer_random_walk: 3.0e-3
gyroscope_noise_density: 1.6968e-04
gyroscope_random_walk: 1.9393e-05
)";

const char* const kAprilgridYaml = R"(target_type: 'aprilgrid'
tagCols: 6
tagRows: 6
tagSize: 0.088
tagSpacing: 0.3
)";

}  // namespace vical::fuzz

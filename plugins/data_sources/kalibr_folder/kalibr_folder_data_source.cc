#include "plugins/data_sources/kalibr_folder/kalibr_folder_data_source.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "core/io/csv.h"
#include "core/util/error.h"
#include "plugins/data_sources/asl/asl_data_source.h"
#include "plugins/data_sources/detection_cache.h"
#include "plugins/data_sources/image_stream.h"
#include "plugins/data_sources/kalibr_rig.h"

namespace vical {
namespace fs = std::filesystem;
namespace {

// Kalibr's imu0.csv; its first row may be a header ("timestamp,omega_x,...") without '#'.
std::vector<ImuSample> ReadKalibrImuCsv(const std::string& path) {
  std::vector<ImuSample> samples;
  static const char* names[6] = {"omega_x", "omega_y", "omega_z", "alpha_x", "alpha_y", "alpha_z"};
  ReadCsv(path, [&](const CsvRow& row) {
    if (samples.empty() && !row.fields.empty() && !row.fields[0].empty() &&
        std::isalpha(static_cast<unsigned char>(row.fields[0][0])))
      return;  // header
    CsvRequireFields(path, row, 7, "timestamp [ns], omega_x, omega_y, omega_z [rad/s], alpha_x, alpha_y, alpha_z [m/s^2]");
    ImuSample s;
    s.t_ns = CsvInt64(path, row, 0, "timestamp");
    double v[6];
    for (int i = 0; i < 6; ++i) v[i] = CsvDouble(path, row, i + 1, names[i]);
    s.gyro = {v[0], v[1], v[2]};
    s.accel = {v[3], v[4], v[5]};
    if (!samples.empty() && s.t_ns <= samples.back().t_ns)
      VICAL_THROW(path << ":" << row.line << ": timestamp " << s.t_ns << " ns is not after the previous sample's");
    samples.push_back(s);
  });
  if (samples.empty()) VICAL_THROW(path << ": no IMU samples");
  return samples;
}

// The images of one camera folder, ordered by the timestamps their names give.
std::vector<AslImage> ListTimestampedImages(const fs::path& dir, const WarningCallback& warn) {
  std::vector<AslImage> list;
  int not_named = 0;
  std::string example;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string stem = entry.path().stem().string(), file = entry.path().filename().string();
    const bool numeric = !stem.empty() && std::all_of(stem.begin(), stem.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
    if (!numeric || stem.size() > 19) {
      if (not_named++ == 0) example = entry.path().string();
      continue;
    }
    list.push_back({std::stoll(stem), file});
  }
  std::sort(list.begin(), list.end(), [](const AslImage& a, const AslImage& b) { return a.t_ns < b.t_ns; });
  for (size_t i = 1; i < list.size(); ++i)
    if (list[i].t_ns == list[i - 1].t_ns)
      VICAL_THROW(dir.string() << ": " << list[i - 1].file << " and " << list[i].file << " have the same timestamp");
  if (not_named > 0 && warn)
    warn(dir.string() + ": " + std::to_string(not_named) + " files are not named <timestamp ns>.<ext> and were ignored (e.g. " +
         example + ")");
  return list;
}

}  // namespace

Dataset KalibrFolderDataSource::Load(const DataSourceRequest& request) const {
  if (!request.more_imus.empty())
    VICAL_THROW(request.path << ": the " << this->name() << " source reads one IMU; a rig's further IMUs ('"
                             << request.more_imus.front() << "', ...) are read from ASL folders (mav0/<name>/data.csv)");
  const fs::path root(request.path);
  if (!fs::is_directory(root)) VICAL_THROW(request.path << ": not a folder");
  request.window.Check();
  const KalibrRig rig = ReadKalibrRig(request, root, *registry_);
  Dataset d;
  d.source = request.path;
  d.imu.noise = rig.imu.noise;
  d.target = rig.target;
  if (!request.cameras_only) d.imu.samples = ReadKalibrImuCsv((root / "imu0.csv").string());
  // Windows count from the first IMU sample, or without an IMU from the first image of any camera.
  std::vector<std::vector<AslImage>> lists;
  int64_t t0 = d.imu.samples.empty() ? INT64_MAX : d.imu.samples.front().t_ns;
  for (const KalibrCamera& kc : rig.cameras) {
    const fs::path dir = root / kc.name;
    if (!fs::is_directory(dir)) VICAL_THROW(dir.string() << ": no image folder for camera '" << kc.name << "' of " << rig.camchain_path);
    lists.push_back(ListTimestampedImages(dir, request.warn));
    if (d.imu.samples.empty() && !lists.back().empty()) t0 = std::min(t0, lists.back().front().t_ns);
  }
  KeepWindow(request.window, &d.imu.samples);
  for (size_t n = 0; n < rig.cameras.size(); ++n) {
    const KalibrCamera& kc = rig.cameras[n];
    CameraStream cam = MakeCameraStream(rig, kc, *registry_);
    const fs::path dir = root / kc.name;
    std::vector<AslImage>& list = lists[n];
    if (!request.window.all())
      list.erase(std::remove_if(list.begin(), list.end(), [&](const AslImage& im) { return !request.window.Contains(im.t_ns, t0); }),
                 list.end());
    const auto detector = registry_->CreateTargetDetector(d.target);
    // The folder's modification time changes when images are added, removed or renamed.
    const DetectionKey key{FileSignature(dir.string()) + " " + std::to_string(list.size()), d.target->Describe(),
                           detector->Describe(), WindowText(request.window)};
    DetectionStats stats;
    cam.frames = DetectCameraImages(request, kc.name, key, ImageFileProducer(list, dir.string(), dir.string()),
                                    list.size(), *detector, *d.target, kc.width, kc.height, dir.string(), &stats);
    cam.detection = stats;
    d.cameras.push_back(std::move(cam));
  }
  return d;
}

}  // namespace vical

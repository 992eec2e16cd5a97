#include "plugins/data_sources/asl/asl_data_source.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "core/io/csv.h"
#include "core/io/kalibr_yaml.h"
#include "core/util/error.h"
#include "plugins/data_sources/detection_cache.h"
#include "plugins/data_sources/kalibr_rig.h"

namespace vical {
namespace fs = std::filesystem;

std::vector<ImuSample> ReadAslImuCsv(const std::string& path) {
  std::vector<ImuSample> samples;
  const char* layout = "timestamp [ns], w_x, w_y, w_z [rad/s], a_x, a_y, a_z [m/s^2]";
  int previous_line = 0;
  ReadCsv(path, [&](const CsvRow& row) {
    CsvRequireFields(path, row, 7, layout);
    ImuSample s;
    s.t_ns = CsvInt64(path, row, 0, "timestamp");
    static const char* names[6] = {"w_x", "w_y", "w_z", "a_x", "a_y", "a_z"};
    double v[6];
    for (int i = 0; i < 6; ++i) v[i] = CsvDouble(path, row, i + 1, names[i]);
    s.gyro = {v[0], v[1], v[2]};
    s.accel = {v[3], v[4], v[5]};
    if (!samples.empty() && s.t_ns <= samples.back().t_ns)
      VICAL_THROW(path << ":" << row.line << ": timestamp " << s.t_ns << " ns is "
                       << (s.t_ns == samples.back().t_ns ? "a duplicate of" : "earlier than")
                       << " the previous sample's (line " << previous_line << ")");
    previous_line = row.line;
    samples.push_back(s);
  });
  if (samples.empty()) VICAL_THROW(path << ": no IMU samples");
  return samples;
}

std::vector<CameraFrame> ReadAslCameraFrames(const std::string& data_csv, const std::string& corners_csv,
                                             const Target& target) {
  std::map<int64_t, CameraFrame> frames;
  const bool have_list = fs::exists(data_csv);
  if (have_list) {
    int64_t previous = 0;
    ReadCsv(data_csv, [&](const CsvRow& row) {
      CsvRequireFields(data_csv, row, 1, "timestamp [ns], filename");
      const int64_t t = CsvInt64(data_csv, row, 0, "timestamp");
      if (!frames.empty() && t <= previous)
        VICAL_THROW(data_csv << ":" << row.line << ": timestamp " << t << " ns is "
                             << (t == previous ? "duplicated" : "not increasing"));
      previous = t;
      frames[t].t_ns = t;
    });
  }
  if (!fs::exists(corners_csv))
    VICAL_THROW(corners_csv << ": not found, and there are no images (data/ with data.csv) to detect the target in");
  std::map<int64_t, std::set<int>> seen;
  int64_t previous = INT64_MIN;
  ReadCsv(corners_csv, [&](const CsvRow& row) {
    CsvRequireFields(corners_csv, row, 4, "timestamp [ns], point_id, u [px], v [px]");
    const int64_t t = CsvInt64(corners_csv, row, 0, "timestamp");
    const long long id = CsvInt64(corners_csv, row, 1, "point_id");
    const double u = CsvDouble(corners_csv, row, 2, "u"), v = CsvDouble(corners_csv, row, 3, "v");
    if (t < previous)
      VICAL_THROW(corners_csv << ":" << row.line << ": timestamp " << t
                              << " ns is earlier than the previous row's; rows must be sorted by time");
    previous = t;
    if (id < 0 || id >= target.num_points())
      VICAL_THROW(corners_csv << ":" << row.line << ": point_id " << id << " is outside the target ("
                              << target.Describe() << " has ids 0.." << target.num_points() - 1 << ")");
    if (have_list && !frames.count(t))
      VICAL_THROW(corners_csv << ":" << row.line << ": timestamp " << t << " ns is not listed in "
                              << data_csv);
    if (!seen[t].insert(static_cast<int>(id)).second)
      VICAL_THROW(corners_csv << ":" << row.line << ": point_id " << id << " appears twice at timestamp "
                              << t << " ns");
    CameraFrame& f = frames[t];
    f.t_ns = t;
    f.corners.push_back({static_cast<int>(id), Eigen::Vector2d(u, v)});
  });
  std::vector<CameraFrame> out;
  out.reserve(frames.size());
  for (auto& [t, f] : frames) out.push_back(std::move(f));
  return out;
}

std::vector<AslImage> ReadAslImageList(const std::string& data_csv) {
  std::vector<AslImage> list;
  ReadCsv(data_csv, [&](const CsvRow& row) {
    CsvRequireFields(data_csv, row, 2, "timestamp [ns], filename");
    const int64_t t = CsvInt64(data_csv, row, 0, "timestamp");
    if (!list.empty() && t <= list.back().t_ns)
      VICAL_THROW(data_csv << ":" << row.line << ": timestamp " << t << " ns is "
                           << (t == list.back().t_ns ? "a duplicate" : "earlier than the previous one"));
    list.push_back({t, row.fields[1]});
  });
  return list;
}

ImageProducer ImageFileProducer(const std::vector<AslImage>& list, const std::string& image_dir,
                                const std::string& listed_in) {
  auto next = std::make_shared<size_t>(0);
  return [&list, image_dir, listed_in, next](EncodedImage* out) {
    if (*next >= list.size()) return false;
    const AslImage& item = list[(*next)++];
    out->t_ns = item.t_ns;
    out->path = (fs::path(image_dir) / item.file).string();
    out->label = out->path;
    if (!fs::exists(out->path)) out->problem = "listed in " + listed_in + " but missing";
    return true;
  };
}

Dataset AslDataSource::Load(const DataSourceRequest& request) const {
  const fs::path root(request.path);
  if (!fs::is_directory(root)) VICAL_THROW(request.path << ": not a dataset folder");
  request.window.Check();
  Dataset d;
  d.source = request.path;
  const KalibrRig rig = ReadKalibrRig(request, root, *registry_);
  d.imu.noise = rig.imu.noise;
  d.target = rig.target;
  d.imu.samples = ReadAslImuCsv((root / "mav0" / "imu0" / "data.csv").string());
  const int64_t t0 = d.imu.samples.front().t_ns;
  KeepWindow(request.window, &d.imu.samples);
  for (const KalibrCamera& kc : rig.cameras) {
    CameraStream cam = MakeCameraStream(rig, kc, *registry_);
    const fs::path dir = root / "mav0" / kc.name;
    const std::string data_csv = (dir / "data.csv").string();
    if (!fs::exists(dir / "corners.csv") && fs::is_directory(dir / "data") && fs::exists(data_csv)) {
      // No detections given: detect the target in the images.
      std::vector<AslImage> list = ReadAslImageList(data_csv);
      if (!request.window.all())
        list.erase(std::remove_if(list.begin(), list.end(),
                                  [&](const AslImage& im) { return !request.window.Contains(im.t_ns, t0); }),
                   list.end());
      const auto detector = registry_->CreateTargetDetector(d.target);
      const DetectionKey key{FileSignature(data_csv) + " " + FileSignature((dir / "data").string()),
                             d.target->Describe(), detector->Describe(), WindowText(request.window)};
      DetectionStats stats;
      cam.frames = DetectCameraImages(request, kc.name, key, ImageFileProducer(list, (dir / "data").string(), data_csv),
                                      list.size(), *detector, *d.target, kc.width, kc.height, data_csv, &stats);
      cam.detection = stats;
    } else {
      cam.frames = ReadAslCameraFrames(data_csv, (dir / "corners.csv").string(), *d.target);
      KeepWindow(request.window, t0, &cam.frames);
    }
    d.cameras.push_back(std::move(cam));
  }
  return d;
}

}  // namespace vical

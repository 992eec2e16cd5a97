#include "plugins/data_sources/asl/asl_data_source.h"

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <thread>

#include "core/io/csv.h"
#include "core/io/kalibr_yaml.h"
#include "core/util/error.h"
#include "plugins/detectors/grey_image.h"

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
    VICAL_THROW(corners_csv << ": not found; detections are required (image detection comes with "
                               "the image data sources)");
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

std::vector<CameraFrame> DetectAslImages(const std::string& data_csv, const std::string& image_dir,
                                         const TargetDetector& detector, int width, int height,
                                         const WarningCallback& warn, int threads) {
  std::vector<CameraFrame> frames;
  std::vector<std::string> files;
  ReadCsv(data_csv, [&](const CsvRow& row) {
    CsvRequireFields(data_csv, row, 2, "timestamp [ns], filename");
    const int64_t t = CsvInt64(data_csv, row, 0, "timestamp");
    if (!frames.empty() && t <= frames.back().t_ns)
      VICAL_THROW(data_csv << ":" << row.line << ": timestamp " << t << " ns is "
                           << (t == frames.back().t_ns ? "a duplicate" : "earlier than the previous one"));
    CameraFrame f;
    f.t_ns = t;
    frames.push_back(f);
    files.push_back(row.fields[1]);
  });
  // Each worker decodes and detects one image at a time; only the corners are kept, so memory does
  // not grow with the recording's length.
  std::atomic<size_t> next{0};
  std::mutex mutex;
  std::vector<std::string> problems;
  auto work = [&] {
    for (size_t i = next++; i < frames.size(); i = next++) {
      const std::string path = (fs::path(image_dir) / files[i]).string();
      std::string problem;
      try {
        if (!fs::exists(path)) {
          problem = path + ": listed in " + data_csv + " but missing";
        } else {
          const cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);
          if (img.empty()) {
            problem = path + ": cannot be decoded (corrupt or truncated image?)";
          } else if (img.cols != width || img.rows != height) {
            problem = path + ": " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
                      ", the camchain says " + std::to_string(width) + "x" + std::to_string(height);
          } else {
            const TargetDetection d = detector.Detect(ViewOf(img));
            if (d.accepted)
              for (size_t k = 0; k < d.ids.size(); ++k) frames[i].corners.push_back({d.ids[k], d.uv[k]});
          }
        }
      } catch (const std::exception& e) {
        problem = path + ": " + e.what();
      }
      if (!problem.empty()) {
        std::lock_guard<std::mutex> lock(mutex);
        problems.push_back(problem);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (!problems.empty() && warn) {
    std::sort(problems.begin(), problems.end());
    for (size_t k = 0; k < problems.size() && k < 5; ++k) warn(problems[k] + " (frame skipped)");
    warn(std::to_string(problems.size()) + " of " + std::to_string(frames.size()) + " images listed in " + data_csv +
         " could not be used; those frames have no detections");
  }
  return frames;
}

Dataset AslDataSource::Load(const DataSourceRequest& request) const {
  const fs::path root(request.path);
  if (!fs::is_directory(root)) VICAL_THROW(request.path << ": not a dataset folder");
  Dataset d;
  d.source = request.path;
  const KalibrImu imu = ReadKalibrImu((root / "imu.yaml").string());
  d.imu.noise = imu.noise;
  d.target = registry_->CreateTarget(ReadKalibrTarget((root / "target.yaml").string()));
  d.imu.samples = ReadAslImuCsv((root / "mav0" / "imu0" / "data.csv").string());
  for (const KalibrCamera& kc : ReadKalibrCamchain((root / "camchain.yaml").string())) {
    CameraStream cam;
    cam.name = kc.name;
    try {
      cam.model = registry_->CreateCameraModel(kc);
    } catch (const Error& e) {
      VICAL_THROW((root / "camchain.yaml").string() << ": camera '" << kc.name << "': " << e.what());
    }
    if (kc.T_cam_imu) cam.T_cam_imu = Pose::FromMatrix(*kc.T_cam_imu);
    cam.timeshift_cam_imu_s = kc.timeshift_cam_imu;
    const fs::path dir = root / "mav0" / kc.name;
    if (!fs::exists(dir / "corners.csv") && fs::is_directory(dir / "data") && fs::exists(dir / "data.csv")) {
      // No detections given: detect the target in the images.
      const auto detector = registry_->CreateTargetDetector(d.target);
      const int threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
      cam.frames = DetectAslImages((dir / "data.csv").string(), (dir / "data").string(), *detector, kc.width,
                                   kc.height, request.warn, threads);
    } else {
      cam.frames = ReadAslCameraFrames((dir / "data.csv").string(), (dir / "corners.csv").string(), *d.target);
    }
    d.cameras.push_back(std::move(cam));
  }
  return d;
}

}  // namespace vical

#include "plugins/data_sources/asl/asl_data_source.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include "core/data/clock_runs.h"
#include "core/io/csv.h"
#include "core/io/kalibr_yaml.h"
#include "core/io/sensor_io.h"
#include "core/util/error.h"
#include "core/util/time.h"
#include "plugins/data_sources/detection_cache.h"
#include "plugins/data_sources/kalibr_rig.h"
#include "plugins/data_sources/sensor_streams.h"

namespace vical {
namespace fs = std::filesystem;

namespace {

// Refuses a repeated stamp, and a stamp earlier than the previous one unless `runs` takes the
// stream's runs of increasing stamps (core/data/clock_runs.h).
void CheckStep(const std::string& path, int line, int64_t t, int64_t previous, int previous_line,
               const std::vector<ClockRun>* runs, const char* what) {
  if (t == previous)
    VICAL_THROW(path << ":" << line << ": timestamp " << t << " ns is a duplicate of the previous " << what
                     << "'s (line " << previous_line << ")");
  if (t < previous && !runs)
    VICAL_THROW(path << ":" << line << ": timestamp " << t << " ns is earlier than the previous " << what
                     << "'s (line " << previous_line << ")");
}

}  // namespace

std::vector<SensorStream> ReadAslSensorStreams(const std::string& mav0, const PluginRegistry& registry,
                                               const TimeWindow& window, int64_t t0_ns, const WarningCallback& warn) {
  std::vector<SensorStream> out;
  std::error_code ec;
  if (!fs::is_directory(mav0, ec)) return out;
  std::vector<fs::path> dirs;
  for (const auto& e : fs::directory_iterator(mav0, ec))
    if (e.is_directory() && fs::exists(e.path() / "sensor.yaml")) dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());
  for (const fs::path& dir : dirs) {
    std::optional<SensorStream> s = OpenSensorStream(dir.filename().string(), ReadSensorConfig((dir / "sensor.yaml").string()),
                                                     registry, dir.string(), warn);
    if (!s) continue;
    s->samples = ReadSensorCsv((dir / "data.csv").string(), s->fields);
    if (t0_ns != INT64_MAX) KeepSensorWindow(window, t0_ns, &s->samples);
    out.push_back(std::move(*s));
  }
  return out;
}

std::vector<ImuSample> ReadAslImuCsv(const std::string& path, std::vector<ClockRun>* runs) {
  std::vector<ImuSample> samples;
  std::vector<int> lines;
  const char* layout = "timestamp [ns], w_x, w_y, w_z [rad/s], a_x, a_y, a_z [m/s^2]";
  ReadCsv(path, [&](const CsvRow& row) {
    CsvRequireFields(path, row, 7, layout);
    ImuSample s;
    s.t_ns = CsvInt64(path, row, 0, "timestamp");
    static const char* names[6] = {"w_x", "w_y", "w_z", "a_x", "a_y", "a_z"};
    double v[6];
    for (int i = 0; i < 6; ++i) v[i] = CsvDouble(path, row, i + 1, names[i]);
    s.gyro = {v[0], v[1], v[2]};
    s.accel = {v[3], v[4], v[5]};
    if (!samples.empty()) CheckStep(path, row.line, s.t_ns, samples.back().t_ns, lines.back(), runs, "sample");
    lines.push_back(row.line);
    samples.push_back(s);
  });
  if (samples.empty()) VICAL_THROW(path << ": no IMU samples");
  if (runs) {
    std::vector<int64_t> t;
    for (const auto& x : samples) t.push_back(x.t_ns);
    *runs = SplitAtBackwardSteps(t, lines);
  }
  return samples;
}

std::vector<CameraFrame> ReadAslCameraFrames(const std::string& data_csv, const std::string& corners_csv,
                                             const Target& target, std::vector<ClockRun>* runs) {
  // Each run of increasing stamps (one unless `runs` is given) is merged on its own: data.csv's
  // n-th run with corners.csv's n-th.
  std::vector<std::map<int64_t, CameraFrame>> frames(1);
  std::vector<int> first_line(1, 0);
  const bool have_list = fs::exists(data_csv);
  if (have_list) {
    int64_t previous = 0;
    int previous_line = 0;
    bool any = false;
    ReadCsv(data_csv, [&](const CsvRow& row) {
      CsvRequireFields(data_csv, row, 1, "timestamp [ns], filename");
      const int64_t t = CsvInt64(data_csv, row, 0, "timestamp");
      if (any) CheckStep(data_csv, row.line, t, previous, previous_line, runs, "frame");
      if (any && t < previous) {
        frames.emplace_back();
        first_line.push_back(row.line);
      }
      if (!any) first_line[0] = row.line;
      any = true;
      previous = t;
      previous_line = row.line;
      frames.back()[t].t_ns = t;
    });
  }
  if (!fs::exists(corners_csv))
    VICAL_THROW(corners_csv << ": not found, and there are no images (data/ with data.csv) to detect the target in");
  std::vector<std::map<int64_t, std::set<int>>> seen(1);
  int64_t previous = INT64_MIN;
  int previous_line = 0;
  size_t run = 0;
  ReadCsv(corners_csv, [&](const CsvRow& row) {
    CsvRequireFields(corners_csv, row, 4, "timestamp [ns], point_id, u [px], v [px]");
    const int64_t t = CsvInt64(corners_csv, row, 0, "timestamp");
    const long long id = CsvInt64(corners_csv, row, 1, "point_id");
    const double u = CsvDouble(corners_csv, row, 2, "u"), v = CsvDouble(corners_csv, row, 3, "v");
    if (t < previous) {
      if (!runs)
        VICAL_THROW(corners_csv << ":" << row.line << ": timestamp " << t
                                << " ns is earlier than the previous row's; rows must be sorted by time");
      ++run;
      if (have_list && run >= frames.size())
        VICAL_THROW(corners_csv << ":" << row.line << ": its timestamps step back more often than those of "
                                << data_csv << " (" << frames.size() - 1
                                << " times): cannot tell which frames the corners belong to");
      if (!have_list) {
        frames.emplace_back();
        first_line.push_back(row.line);
      }
      seen.emplace_back();
    }
    if (previous == INT64_MIN && !have_list) first_line[0] = row.line;
    previous = t;
    previous_line = row.line;
    if (id < 0 || id >= target.num_points())
      VICAL_THROW(corners_csv << ":" << row.line << ": point_id " << id << " is outside the target ("
                              << target.Describe() << " has ids 0.." << target.num_points() - 1 << ")");
    if (have_list && !frames[run].count(t))
      VICAL_THROW(corners_csv << ":" << row.line << ": timestamp " << t << " ns is not listed in " << data_csv
                              << (frames.size() > 1 ? " (in the same part between backward time steps)" : ""));
    if (!seen[run][t].insert(static_cast<int>(id)).second)
      VICAL_THROW(corners_csv << ":" << row.line << ": point_id " << id << " appears twice at timestamp "
                              << t << " ns");
    CameraFrame& f = frames[run][t];
    f.t_ns = t;
    f.corners.push_back({static_cast<int>(id), Eigen::Vector2d(u, v)});
  });
  (void)previous_line;
  std::vector<CameraFrame> out;
  if (runs) runs->clear();
  for (size_t r = 0; r < frames.size(); ++r) {
    ClockRun cr;
    cr.begin = out.size();
    cr.first_line = first_line[r];
    for (auto& [t, f] : frames[r]) {
      f.corners.shrink_to_fit();  // kept for the whole run: without the growth's spare capacity
      out.push_back(std::move(f));
    }
    cr.end = out.size();
    if (cr.end > cr.begin) cr.first_ns = out[cr.begin].t_ns, cr.last_ns = out[cr.end - 1].t_ns;
    if (runs) runs->push_back(cr);
  }
  return out;
}

std::vector<AslImage> ReadAslImageList(const std::string& data_csv, std::vector<ClockRun>* runs) {
  std::vector<AslImage> list;
  std::vector<int> lines;
  ReadCsv(data_csv, [&](const CsvRow& row) {
    CsvRequireFields(data_csv, row, 2, "timestamp [ns], filename");
    const int64_t t = CsvInt64(data_csv, row, 0, "timestamp");
    if (!list.empty()) CheckStep(data_csv, row.line, t, list.back().t_ns, lines.back(), runs, "image");
    lines.push_back(row.line);
    list.push_back({t, row.fields[1]});
  });
  if (runs) {
    std::vector<int64_t> t;
    for (const auto& x : list) t.push_back(x.t_ns);
    *runs = SplitAtBackwardSteps(t, lines);
  }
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
  const std::string imu_csv = (root / "mav0" / "imu0" / "data.csv").string();
  std::vector<ClockRun> imu_runs;
  if (!request.cameras_only) d.imu.samples = ReadAslImuCsv(imu_csv, &imu_runs);

  // Every camera's frames (corners given) or image list (to detect in), in file order with their
  // runs of increasing stamps; then one run per stream is kept where a clock stepped back.
  struct Pending {
    const KalibrCamera* kc;
    std::string data_csv;
    bool detect = false;
    std::vector<AslImage> list;
    std::vector<CameraFrame> frames;
    std::vector<ClockRun> runs;
  };
  // A camera folder the camchain does not list is left out, and said so (a subset of a rig is
  // calibrated on purpose, a camchain from another rig by mistake).
  if (const fs::path mav0 = root / "mav0"; fs::is_directory(mav0)) {
    std::set<std::string> listed;
    for (const KalibrCamera& kc : rig.cameras) listed.insert(kc.name);
    std::vector<std::string> extra;
    for (const auto& entry : fs::directory_iterator(mav0)) {
      const std::string name = entry.path().filename().string();
      if (entry.is_directory() && name.rfind("cam", 0) == 0 && !listed.count(name)) extra.push_back(name);
    }
    std::sort(extra.begin(), extra.end());
    for (const auto& name : extra)
      if (request.warn)
        request.warn((mav0 / name).string() + ": camera '" + name + "' is not in " + rig.camchain_path +
                     " and is left out (add it to the camchain to use it)");
  }
  std::vector<Pending> pending;
  for (const KalibrCamera& kc : rig.cameras) {
    Pending p;
    p.kc = &kc;
    const fs::path dir = root / "mav0" / kc.name;
    p.data_csv = (dir / "data.csv").string();
    p.detect = !fs::exists(dir / "corners.csv") && fs::is_directory(dir / "data") && fs::exists(p.data_csv);
    if (p.detect) p.list = ReadAslImageList(p.data_csv, &p.runs);
    else p.frames = ReadAslCameraFrames(p.data_csv, (dir / "corners.csv").string(), *d.target, &p.runs);
    pending.push_back(std::move(p));
  }
  // A clock that jumped steps back once or twice; a file whose stamps step back more often is not
  // in time order at all, and is refused as before.
  auto refuse_disorder = [](const std::vector<ClockRun>& runs, const std::string& path) {
    if (runs.size() > kMaxClockRuns)
      VICAL_THROW(path << ":" << runs[1].first_line << ": timestamp " << runs[1].first_ns
                       << " ns is earlier than the previous one's, and the stamps step back " << runs.size() - 1
                       << " times in all: the rows are not in time order (a clock that jumped steps back at most "
                       << kMaxClockRuns - 1 << " times)");
  };
  refuse_disorder(imu_runs, imu_csv);
  bool stepped = imu_runs.size() > 1;
  for (const auto& p : pending) {
    refuse_disorder(p.runs, p.data_csv);
    stepped = stepped || p.runs.size() > 1;
    // Without an IMU there is no clock to choose a run by.
    if (request.cameras_only && p.runs.size() > 1)
      VICAL_THROW(p.data_csv << ":" << p.runs[1].first_line << ": timestamp " << p.runs[1].first_ns
                             << " ns is earlier than the previous one's; a camera calibration needs stamps in time order");
  }
  if (stepped) {
    std::vector<std::vector<ClockRun>> cam_runs;
    std::vector<std::string> where;
    std::vector<int64_t> shift;
    for (const auto& p : pending) {
      cam_runs.push_back(p.runs);
      // The lines of a camera's runs are data.csv's where it lists the frames.
      where.push_back(fs::exists(p.data_csv) ? p.data_csv : (fs::path(p.data_csv).parent_path() / "corners.csv").string());
      shift.push_back(SecondsToNs(p.kc->timeshift_cam_imu.value_or(0.0)));
    }
    const ClockRunChoice c = ChooseClockRuns(imu_runs, imu_csv, cam_runs, where, shift);
    const ClockRun& ir = imu_runs[c.imu];
    d.imu.samples = std::vector<ImuSample>(d.imu.samples.begin() + ir.begin, d.imu.samples.begin() + ir.end);
    for (size_t k = 0; k < pending.size(); ++k) {
      Pending& p = pending[k];
      if (p.runs.empty()) continue;
      const ClockRun& r = p.runs[c.cameras[k]];
      if (p.detect) p.list = std::vector<AslImage>(p.list.begin() + r.begin, p.list.begin() + r.end);
      else p.frames = std::vector<CameraFrame>(p.frames.begin() + r.begin, p.frames.begin() + r.end);
    }
    for (const auto& n : c.notes) {
      d.notes.push_back(n);
      if (request.warn) request.warn(n);
    }
  }

  // Windows count from the first IMU sample, or without an IMU from the first camera frame.
  int64_t t0 = INT64_MAX;
  if (!d.imu.samples.empty()) t0 = d.imu.samples.front().t_ns;
  else
    for (const Pending& p : pending) {
      if (!p.list.empty()) t0 = std::min(t0, p.list.front().t_ns);
      if (!p.frames.empty()) t0 = std::min(t0, p.frames.front().t_ns);
    }
  KeepWindow(request.window, &d.imu.samples);
  // A rig's further IMUs: their samples (in time order; no clock-run choice: refused if their stamps
  // step back) and noise, the window counted from the reference's first sample.
  for (const std::string& name : request.more_imus) {
    const fs::path dir = root / "mav0" / name;
    const std::string csv = (dir / "data.csv").string(), yaml = (fs::path(rig.imu_path).parent_path() / (name + ".yaml")).string();
    if (!fs::exists(csv)) VICAL_THROW(request.path << ": IMU '" << name << "' has no " << csv);
    if (!fs::exists(yaml)) VICAL_THROW(request.path << ": IMU '" << name << "' has no " << yaml << " (its noise, Kalibr's imu.yaml keys)");
    ImuStream more;
    more.name = name;
    more.noise = ReadKalibrImu(yaml).noise;
    std::vector<ClockRun> runs;
    more.samples = ReadAslImuCsv(csv, &runs);
    if (runs.size() > 1)
      VICAL_THROW(csv << ":" << runs[1].first_line << ": timestamp " << runs[1].first_ns
                      << " ns is earlier than the previous one's: a further IMU's stamps must be in time order");
    if (!request.window.all() && !d.imu.samples.empty())
      more.samples.erase(std::remove_if(more.samples.begin(), more.samples.end(),
                                        [&](const ImuSample& s) { return !request.window.Contains(s.t_ns, t0); }),
                         more.samples.end());
    d.more_imus.push_back(std::move(more));
  }
  if (!request.cameras_only) d.sensors = ReadAslSensorStreams((root / "mav0").string(), *registry_, request.window, t0, request.warn);
  for (Pending& p : pending) {
    const KalibrCamera& kc = *p.kc;
    CameraStream cam = MakeCameraStream(rig, kc, *registry_);
    const fs::path dir = root / "mav0" / kc.name;
    if (p.detect) {
      // No detections given: detect the target in the images.
      std::vector<AslImage>& list = p.list;
      if (!request.window.all())
        list.erase(std::remove_if(list.begin(), list.end(),
                                  [&](const AslImage& im) { return !request.window.Contains(im.t_ns, t0); }),
                   list.end());
      const auto detector = registry_->CreateTargetDetector(d.target);
      // The cache key names the part kept: a different choice is a different set of frames.
      std::string window = WindowText(request.window);
      if (stepped && !list.empty()) window += " run " + std::to_string(list.front().t_ns);
      const DetectionKey key{FileSignature(p.data_csv) + " " + FileSignature((dir / "data").string()),
                             d.target->Describe(), detector->Describe(), window};
      DetectionStats stats;
      cam.frames = DetectCameraImages(request, kc.name, key, ImageFileProducer(list, (dir / "data").string(), p.data_csv),
                                      list.size(), *detector, *d.target, kc.width, kc.height, p.data_csv, &stats);
      cam.detection = stats;
    } else {
      cam.frames = std::move(p.frames);
      KeepWindow(request.window, t0, &cam.frames);
    }
    d.cameras.push_back(std::move(cam));
  }
  return d;
}

}  // namespace vical

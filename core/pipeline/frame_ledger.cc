#include "core/pipeline/frame_ledger.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "core/io/json_writer.h"
#include "core/pipeline/fit_plots.h"
#include "core/pipeline/json_reader.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

namespace {

// Why a frame of the stream has no reprojection factor.
std::string WhyUnused(const Dataset& dataset, const FittedCalibration& fit, const CameraFrame& f, int index) {
  for (const RejectedFrame& r : fit.report.init.rejected_frames)
    if (r.frame_index == index)
      return (r.stage == "fit" ? "rejected by the fit: " : "rejected by the initialisation: ") + r.reason;
  const int64_t t_imu = f.t_ns + SecondsToNs(fit.report.timeshift_cam_imu_s);
  for (const DataExclusion& x : dataset.exclusions)
    if (x.Concerns(dataset.cameras[fit.camera_index].name) && x.Contains(t_imu)) return "excluded by screening: " + x.message;
  if (static_cast<int>(f.corners.size()) < fit.profile.init.min_corners)
    return "too few corners (" + std::to_string(f.corners.size()) + ", fewer than init.min_corners " +
           std::to_string(fit.profile.init.min_corners) + ")";
  return "outside the IMU time range (with the time-offset padding) or next to an excluded stretch";
}

}  // namespace

FrameLedger MakeFrameLedger(const Dataset& dataset, const FittedCalibration& fit) {
  const CameraStream& cam = dataset.cameras[fit.camera_index];
  FrameLedger ledger;
  ledger.camera = cam.name;
  ledger.sigma_px = fit.profile.estimation.camera.sigma_px;
  if (cam.detection) {
    ledger.images = cam.detection->images;
    ledger.images_without_target = cam.detection->images - cam.detection->skipped - cam.detection->with_target;
  }
  std::map<int, const FrameResiduals*> residuals;
  const std::vector<FrameResiduals> by_frame = CornerResidualsByFrame(dataset, fit);
  for (const auto& r : by_frame) residuals[r.frame_index] = &r;
  const PoseSpline& pose = fit.problem->pose();
  const int64_t shift = SecondsToNs(fit.report.timeshift_cam_imu_s);
  // Frames the profile excluded by hand are no longer in the stream: merged in by time.
  std::vector<std::pair<int64_t, int>> order;  // t, index (>= 0: stream, < 0: -1 - excluded)
  for (size_t i = 0; i < cam.frames.size(); ++i) order.push_back({cam.frames[i].t_ns, static_cast<int>(i)});
  for (size_t i = 0; i < dataset.excluded_frames.size(); ++i)
    if (dataset.excluded_frames[i].camera == cam.name) order.push_back({dataset.excluded_frames[i].t_ns, -1 - static_cast<int>(i)});
  std::sort(order.begin(), order.end());
  for (const auto& [t, index] : order) {
    FrameRecord rec;
    rec.t_ns = t;
    const int64_t t_imu = t + shift;
    if (t_imu >= pose.spline.t0_ns() && t_imu < pose.spline.end_ns()) {
      rec.has_pose = true;
      rec.T_target_imu = pose.T_target_imu(pose.RelativeSeconds(t_imu));
    }
    if (index < 0) {
      rec.corners = dataset.excluded_frames[-1 - index].corners;
      rec.reason = "excluded by the profile (data.exclude_frames)";
      ledger.frames.push_back(rec);
      continue;
    }
    const CameraFrame& f = cam.frames[index];
    rec.corners = static_cast<int>(f.corners.size());
    const auto it = residuals.find(index);
    if (it == residuals.end()) {
      rec.reason = WhyUnused(dataset, fit, f, index);
      ledger.frames.push_back(rec);
      continue;
    }
    rec.used = true;
    const std::vector<double>& w = it->second->whitened;
    double sq = 0;
    for (size_t j = 0; j < f.corners.size(); ++j) {
      const double du = w[2 * j] * ledger.sigma_px, dv = w[2 * j + 1] * ledger.sigma_px;
      sq += du * du + dv * dv;
      ledger.corners.push_back({t, f.corners[j].point_id, f.corners[j].uv.x(), f.corners[j].uv.y(), du, dv});
    }
    rec.reprojection_px_rms = std::sqrt(sq / std::max<size_t>(1, 2 * f.corners.size()));
    ledger.frames.push_back(rec);
  }
  return ledger;
}

void WriteFrameLedger(const FrameLedger& ledger, const std::string& dir) {
  const std::filesystem::path d(dir);
  JsonWriter w;
  w.BeginObject();
  w.Key("format").Value("vical frame ledger");
  w.Key("version").Value(1);
  w.Key("camera").Value(ledger.camera);
  w.Key("sigma_px").Value(ledger.sigma_px);
  w.Key("images").Value(ledger.images);
  w.Key("images_without_target").Value(ledger.images_without_target);
  w.Key("frames").BeginArray();
  for (const FrameRecord& f : ledger.frames) {
    w.BeginObject();
    w.Key("t_ns").Value(static_cast<long long>(f.t_ns));
    w.Key("corners").Value(f.corners);
    w.Key("used").Value(f.used);
    w.Key("reason").Value(f.reason);
    w.Key("reprojection_px_rms").Value(f.reprojection_px_rms);
    if (f.has_pose) {
      const Eigen::Quaterniond q(f.T_target_imu.R);
      w.Key("T_target_imu").BeginObject();
      w.Key("q_xyzw").Value(Eigen::MatrixXd(Eigen::Vector4d(q.x(), q.y(), q.z(), q.w())));
      w.Key("t").Value(Eigen::MatrixXd(f.T_target_imu.t));
      w.EndObject();
    }
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  std::ostringstream csv;
  csv << "#timestamp [ns],point_id,u [px],v [px],du [px],dv [px]\n";
  char buf[160];
  for (const CornerResidual& c : ledger.corners) {
    std::snprintf(buf, sizeof buf, "%lld,%d,%.4f,%.4f,%.5g,%.5g\n", static_cast<long long>(c.t_ns), c.point_id, c.u, c.v,
                  c.du, c.dv);
    csv << buf;
  }
  WriteFileAtomically((d / "corner-residuals.csv").string(), csv.str());
  w.WriteFile((d / "frames.json").string());
}

FrameLedger ReadFrameLedger(const std::string& dir, bool with_corners) {
  const std::string path = (std::filesystem::path(dir) / "frames.json").string();
  const nlohmann::json doc = ParseJsonFile(path, "frame ledger (frames.json)");
  const JsonReader r{path};
  FrameLedger l;
  l.camera = r.String(r.Key(doc, "", "camera"), "/camera");
  l.sigma_px = r.Number(r.Key(doc, "", "sigma_px"), "/sigma_px");
  l.images = r.Int(r.Key(doc, "", "images"), "/images");
  l.images_without_target = r.Int(r.Key(doc, "", "images_without_target"), "/images_without_target");
  const nlohmann::json& frames = r.Array(doc, "", "frames");
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string at = "/frames/" + std::to_string(i);
    const nlohmann::json& f = frames[i];
    FrameRecord rec;
    const nlohmann::json& t = r.Key(f, at, "t_ns");
    if (!t.is_number_integer()) r.Fail(at + "/t_ns", "expected an integer");
    rec.t_ns = t.get<long long>();
    rec.corners = r.Int(r.Key(f, at, "corners"), at + "/corners");
    rec.used = r.Bool(r.Key(f, at, "used"), at + "/used");
    rec.reason = r.String(r.Key(f, at, "reason"), at + "/reason");
    rec.reprojection_px_rms = r.Number(r.Key(f, at, "reprojection_px_rms"), at + "/reprojection_px_rms");
    if (f.contains("T_target_imu")) {
      const std::string p_at = at + "/T_target_imu";
      const nlohmann::json& p = f["T_target_imu"];
      const Eigen::VectorXd q = r.Vector(r.Key(p, p_at, "q_xyzw"), p_at + "/q_xyzw", 4);
      const Eigen::VectorXd tt = r.Vector(r.Key(p, p_at, "t"), p_at + "/t", 3);
      if (!q.allFinite() || std::abs(q.norm() - 1) > 1e-6) r.Fail(p_at + "/q_xyzw", "expected a unit quaternion");
      rec.has_pose = true;
      rec.T_target_imu = Pose(Eigen::Quaterniond(q[3], q[0], q[1], q[2]).toRotationMatrix(), tt);
    }
    l.frames.push_back(std::move(rec));
  }
  if (!with_corners) return l;
  const std::string csv = (std::filesystem::path(dir) / "corner-residuals.csv").string();
  std::ifstream in(csv);
  if (!in) VICAL_THROW(csv << ": cannot be opened");
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    CornerResidual c;
    long long t = 0;
    if (std::sscanf(line.c_str(), "%lld,%d,%lf,%lf,%lf,%lf", &t, &c.point_id, &c.u, &c.v, &c.du, &c.dv) != 6)
      VICAL_THROW(csv << ":" << n << ": expected timestamp,point_id,u,v,du,dv");
    c.t_ns = t;
    l.corners.push_back(c);
  }
  return l;
}

}  // namespace vical

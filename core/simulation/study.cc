#include "core/simulation/study.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "core/estimator/imu_intrinsics.h"
#include "core/geometry/so3.h"
#include "core/io/json_writer.h"
#include "core/pipeline/compare.h"
#include "core/pipeline/json_reader.h"

namespace vical {
namespace fs = std::filesystem;

const std::vector<std::string>& StudyParameterNames() {
  static const std::vector<std::string> names = {"t_x", "t_y", "t_z", "rot_x", "rot_y", "rot_z", "timeshift"};
  return names;
}

void CompareToTruth(const CalibrationReport& r, const SimulationTruth& t, std::vector<double>* errors,
                    std::vector<double>* sigmas) {
  errors->clear();
  sigmas->clear();
  const Eigen::Vector3d dt = r.T_cam_imu.t - t.T_cam_imu.t;
  const Eigen::Vector3d dr = LogSO3(r.T_cam_imu.R * t.T_cam_imu.R.transpose());  // left, camera frame
  for (int i = 0; i < 3; ++i) {
    errors->push_back(dt[i]);
    sigmas->push_back(r.sigma_translation_m[i]);
  }
  for (int i = 0; i < 3; ++i) {
    errors->push_back(dr[i]);
    sigmas->push_back(r.sigma_rotation_rad[i]);
  }
  errors->push_back(r.timeshift_cam_imu_s - t.timeshift_cam_imu_s);
  sigmas->push_back(r.sigma_timeshift_s);
}

namespace {
// The error of an estimated IMU intrinsic parameter (named `prefix` + "accel_M", ...: "imu." for the
// reference IMU, "imu1." for a further one) against the truth; false for another parameter.
bool IntrinsicError(const ParameterEstimate& p, const std::string& prefix, const ImuIntrinsics& x, Eigen::VectorXd* e) {
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> A = x.A;
  if (p.name == prefix + "accel_M") *e = p.value - LowerTriangularParameters(x.M_a);
  else if (p.name == prefix + "gyro_M") *e = p.value - LowerTriangularParameters(x.M_g);
  else if (p.name == prefix + "A") *e = p.value - Eigen::Map<const Eigen::VectorXd>(A.data(), 9);
  else if (p.name == prefix + "ry_i") *e = p.value - x.r_y;
  else if (p.name == prefix + "rz_i") *e = p.value - x.r_z;
  else if (p.name == prefix + "C_gyro_i") {
    const Eigen::Quaterniond q(p.value[3], p.value[0], p.value[1], p.value[2]);
    *e = LogSO3(q.normalized().toRotationMatrix() * x.C_gyro_i.transpose());
  } else {
    return false;
  }
  return true;
}
// The error of an estimated camera-side effect parameter (the first camera's) against the truth;
// false for another parameter.
bool CameraSideError(const ParameterEstimate& p, const SimulationTruth& t, Eigen::VectorXd* e) {
  auto vector = [](const std::vector<double>& v) { return Eigen::Map<const Eigen::VectorXd>(v.data(), v.size()); };
  if (p.name == "timeshift_drift") *e = p.value - Eigen::VectorXd::Constant(1, t.timeshift_drift);
  else if (p.name == "line_delay") *e = p.value - Eigen::VectorXd::Constant(1, t.line_delay_s);
  else if (p.name == "target_scale") *e = p.value - Eigen::VectorXd::Constant(1, t.target_scale);
  else if (p.name == "camera.intrinsics" && static_cast<size_t>(p.value.size()) == t.intrinsics.size())
    *e = p.value - vector(t.intrinsics);
  else if (p.name == "camera.distortion_coeffs" && static_cast<size_t>(p.value.size()) == t.distortion_coeffs.size())
    *e = p.value - vector(t.distortion_coeffs);
  else return false;
  return true;
}

// One entry per scalar of parameter `p` with error `e`: "name[i]", the error and its sigma.
void AddScalars(const ParameterEstimate& p, const Eigen::VectorXd& e, std::vector<std::string>* names,
                std::vector<double>* errors, std::vector<double>* sigmas) {
  for (int i = 0; i < e.size(); ++i) {
    names->push_back(p.name + "[" + std::to_string(i) + "]");
    errors->push_back(e[i]);
    sigmas->push_back(p.sigma[i]);
  }
}

}  // namespace

void CompareImuIntrinsics(const CalibrationReport& r, const SimulationTruth& t, std::vector<std::string>* names,
                          std::vector<double>* errors, std::vector<double>* sigmas) {
  names->clear();
  errors->clear();
  sigmas->clear();
  for (const ParameterEstimate& p : r.parameters) {
    Eigen::VectorXd e;
    if (IntrinsicError(p, "imu.", t.imu_intrinsics, &e) || CameraSideError(p, t, &e)) AddScalars(p, e, names, errors, sigmas);
  }
}

void CompareRigToTruth(const CalibrationReport& r, const SimulationTruth& t, std::vector<std::string>* names,
                       std::vector<double>* errors, std::vector<double>* sigmas) {
  names->clear();
  errors->clear();
  sigmas->clear();
  if (r.cameras.size() < 2) return;
  // The truth of every camera by name (the first is the top-level truth).
  std::map<std::string, std::pair<Pose, double>> truth = {{"cam0", {t.T_cam_imu, t.timeshift_cam_imu_s}}};
  for (const CameraTruth& c : t.more_cameras) truth[c.name] = {c.T_cam_imu, c.timeshift_cam_imu_s};
  auto add = [&](const std::string& prefix, const Pose& estimate, const Pose& true_pose, const Eigen::Vector3d& sigma_t,
                 const Eigen::Vector3d& sigma_r) {
    const Eigen::Vector3d dt = estimate.t - true_pose.t;
    const Eigen::Vector3d dr = LogSO3(estimate.R * true_pose.R.transpose());
    for (int i = 0; i < 3; ++i) {
      names->push_back(prefix + ".t_" + "xyz"[i]);
      errors->push_back(dt[i]);
      sigmas->push_back(sigma_t[i]);
    }
    for (int i = 0; i < 3; ++i) {
      names->push_back(prefix + ".rot_" + "xyz"[i]);
      errors->push_back(dr[i]);
      sigmas->push_back(sigma_r[i]);
    }
  };
  for (size_t k = 1; k < r.cameras.size(); ++k) {
    const RigCameraResult& c = r.cameras[k];
    const auto it = truth.find(c.name), prev = truth.find(c.previous);
    if (it == truth.end() || prev == truth.end()) continue;
    add(c.name, c.T_cam_imu, it->second.first, c.sigma_translation_m, c.sigma_rotation_rad);
    names->push_back(c.name + ".timeshift");
    errors->push_back(c.timeshift_cam_imu_s - it->second.second);
    sigmas->push_back(c.sigma_timeshift_s);
    add("T_" + c.name + "_" + c.previous, c.T_cn_cnm1, it->second.first * prev->second.first.Inverse(),
        c.sigma_T_cn_cnm1_translation_m, c.sigma_T_cn_cnm1_rotation_rad);
  }
  // Further IMUs: mount, clock and intrinsics.
  for (const RigImuResult& m : r.imus) {
    const auto it = std::find_if(t.more_imus.begin(), t.more_imus.end(), [&](const ImuTruth& x) { return x.name == m.name; });
    if (it == t.more_imus.end()) continue;
    add(m.name, m.T_i_b, it->T_i_b, m.sigma_translation_m, m.sigma_rotation_rad);
    names->push_back(m.name + ".timeshift");
    errors->push_back(m.time_offset_s - it->time_offset_s);
    sigmas->push_back(m.sigma_time_offset_s);
    for (const ParameterEstimate& p : r.parameters) {
      Eigen::VectorXd e;
      if (IntrinsicError(p, m.name + ".", it->intrinsics, &e)) AddScalars(p, e, names, errors, sigmas);
    }
  }
}

void CompareSensorsToTruth(const CalibrationReport& r, const SimulationTruth& t, const PluginRegistry& registry,
                           std::vector<std::string>* names, std::vector<double>* errors, std::vector<double>* sigmas) {
  names->clear();
  errors->clear();
  sigmas->clear();
  for (const SimulationTruth::SensorTruth& st : t.sensors) {
    auto model = registry.CreateSensor(st.type);
    model->Configure(st.values);
    std::map<std::string, std::vector<double>> truth = model->ConfiguredValues();
    truth["time_offset"] = {st.values.NumberOr("time_offset", 0.0)};
    for (const ParameterEstimate& p : r.parameters) {
      if (p.name.rfind(st.name + ".", 0) != 0) continue;
      const auto it = truth.find(p.name.substr(st.name.size() + 1));
      if (it == truth.end() || static_cast<int>(it->second.size()) != p.value.size()) continue;
      const Eigen::Map<const Eigen::VectorXd> x(it->second.data(), it->second.size());
      Eigen::VectorXd e;
      if (p.value.size() == 4 && p.sigma.size() == 3) {  // a rotation as its quaternion (x, y, z, w)
        const Eigen::Quaterniond q(p.value[3], p.value[0], p.value[1], p.value[2]), q_true(x[3], x[0], x[1], x[2]);
        e = LogSO3(q.normalized().toRotationMatrix() * q_true.normalized().toRotationMatrix().transpose());
      } else {
        e = p.value - x;
      }
      AddScalars(p, e, names, errors, sigmas);
    }
  }
}

TrialResult RunStudyTrial(const Scenario& sc, const Profile& profile, const PluginRegistry& registry, int i) {
  TrialResult tr;
  tr.trial = i;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    SimulationTruth truth;
    const Dataset d = Simulate(sc, registry, i, &truth);
    const CalibrationReport r = CalibrateDataset(d, profile, registry, {});
    CompareToTruth(r, truth, &tr.errors, &tr.sigmas);
    tr.names = StudyParameterNames();
    std::vector<std::string> n;
    std::vector<double> e, s;
    for (auto compare : {CompareImuIntrinsics, CompareRigToTruth}) {
      compare(r, truth, &n, &e, &s);
      tr.names.insert(tr.names.end(), n.begin(), n.end());
      tr.errors.insert(tr.errors.end(), e.begin(), e.end());
      tr.sigmas.insert(tr.sigmas.end(), s.begin(), s.end());
    }
    CompareSensorsToTruth(r, truth, registry, &n, &e, &s);
    tr.names.insert(tr.names.end(), n.begin(), n.end());
    tr.errors.insert(tr.errors.end(), e.begin(), e.end());
    tr.sigmas.insert(tr.sigmas.end(), s.begin(), s.end());
    tr.ok = r.solver.converged && r.covariance_ok;
    if (!tr.ok) tr.error = r.solver.converged ? "covariance failed" : "did not converge: " + r.solver.termination;
  } catch (const std::exception& e) {
    tr.error = e.what();
  }
  tr.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return tr;
}

StudyResult RunStudy(const Scenario& sc, const Profile& profile, const PluginRegistry& registry, int trials,
                     const std::function<void(const TrialResult&)>& on_trial) {
  std::vector<TrialResult> results;
  for (int i = 0; i < trials; ++i) {
    results.push_back(RunStudyTrial(sc, profile, registry, i));
    if (on_trial) on_trial(results.back());
  }
  return SummarizeStudy(std::move(results), trials);
}

StudyResult SummarizeStudy(std::vector<TrialResult> trial_results, int trials) {
  std::sort(trial_results.begin(), trial_results.end(),
            [](const TrialResult& a, const TrialResult& b) { return a.trial < b.trial; });
  StudyResult res;
  res.trials = trials;
  for (const auto& t : trial_results) res.failures += t.ok ? 0 : 1;
  res.trial_results = std::move(trial_results);
  std::vector<std::string> names = StudyParameterNames();
  for (const auto& t : res.trial_results)
    if (t.ok) {
      names = t.names;
      break;
    }
  for (size_t p = 0; p < names.size(); ++p) {
    StudyRow row;
    row.parameter = names[p];
    // Display units: mm, deg, ms for the extrinsics and time offset; mm for lever arms, mrad
    // for C_gyro_i, 1e-3 for scale/misalignment and g-sensitivity.
    const std::string& nm = names[p];
    // A rig's further cameras: "cam1.t_x", "cam1.rot_x", "cam1.timeshift", "T_cam1_cam0.t_x".
    const std::string leaf = nm.substr(nm.rfind('.') == std::string::npos ? 0 : nm.rfind('.') + 1);
    const bool rig = nm.rfind("imu.", 0) != 0 && nm.find('.') != std::string::npos &&
                     (leaf.rfind("t_", 0) == 0 || leaf.rfind("rot_", 0) == 0 || leaf == "timeshift");
    // A further IMU's intrinsics ("imu1.ry_i[0]") in the units of the reference's ("imu.ry_i").
    const bool further_imu = nm.size() > 4 && nm.rfind("imu", 0) == 0 && std::isdigit(static_cast<unsigned char>(nm[3]));
    const std::string unit_name = further_imu ? "imu." + nm.substr(nm.find('.') + 1) : nm;
    // A sensor plugin's stream ("mag0.hard_iron[0]"): letters and a number that are no camera's or
    // IMU's, in the plugin's own units (its time offset in ms).
    const size_t dot = nm.find('.');
    const size_t digits = dot == std::string::npos ? 0 : nm.find_first_of("0123456789");
    const bool sensor = !rig && !further_imu && dot != std::string::npos && digits > 0 && digits < dot &&
                        nm.find_first_not_of("0123456789", digits) == dot && nm.rfind("cam", 0) != 0 &&
                        nm.rfind("imu", 0) != 0;
    if (sensor && nm.find(".time_offset[") != std::string::npos) row.unit = "ms", row.scale = 1e3;
    else if (sensor) row.unit = "own", row.scale = 1;  // the unit results.json gives the parameter
    else if (rig && leaf.rfind("t_", 0) == 0) row.unit = "mm", row.scale = 1e3;
    else if (rig && leaf.rfind("rot_", 0) == 0) row.unit = "deg", row.scale = 180.0 / M_PI;
    else if (rig) row.unit = "ms", row.scale = 1e3;
    else if (p < 3) row.unit = "mm", row.scale = 1e3;
    else if (p < 6) row.unit = "deg", row.scale = 180.0 / M_PI;
    else if (p == 6) row.unit = "ms", row.scale = 1e3;
    else if (unit_name.rfind("imu.ry_i", 0) == 0 || unit_name.rfind("imu.rz_i", 0) == 0) row.unit = "mm", row.scale = 1e3;
    else if (unit_name.rfind("imu.C_gyro_i", 0) == 0) row.unit = "mrad", row.scale = 1e3;
    else if (nm.rfind("timeshift_drift", 0) == 0) row.unit = "ppm", row.scale = 1e6;
    else if (nm.rfind("line_delay", 0) == 0) row.unit = "us/row", row.scale = 1e6;
    else if (nm.rfind("camera.intrinsics", 0) == 0) row.unit = "px", row.scale = 1;
    else if (nm.rfind("camera.distortion", 0) == 0) row.unit = "1", row.scale = 1;
    else row.unit = "1e-3", row.scale = 1e3;
    double s = 0, ss = 0, sig = 0, z2 = 0, in4 = 0;
    for (const auto& t : res.trial_results) {
      if (!t.ok || p >= t.errors.size()) continue;
      const double e = t.errors[p], sg = t.sigmas[p];
      s += e;
      ss += e * e;
      sig += sg;
      z2 += (e / sg) * (e / sg);
      in4 += std::abs(e) <= 4 * sg ? 1 : 0;
      ++row.n;
    }
    if (row.n > 0) {
      row.mean_error = s / row.n;
      row.rms_error = std::sqrt(ss / row.n);
      row.std_error = row.n > 1 ? std::sqrt(std::max(0.0, (ss - s * s / row.n) / (row.n - 1))) : 0.0;
      row.mean_sigma = sig / row.n;
      row.mean_squared_z = z2 / row.n;
      row.within_4_sigma = in4 / row.n;
    }
    res.rows.push_back(row);
  }
  return res;
}

std::string FormatStudyTable(const StudyResult& r) {
  std::ostringstream os;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%d trials, %d failed\n", r.trials, r.failures);
  os << buf;
  std::snprintf(buf, sizeof buf, "%-18s %-4s %12s %12s %12s %10s %9s\n", "parameter", "unit", "mean err", "std err",
                "mean sigma", "mean z^2", "<=4 sig");
  os << buf;
  for (const auto& row : r.rows) {
    std::snprintf(buf, sizeof buf, "%-18s %-4s %12.5f %12.5f %12.5f %10.3f %8.1f%%\n", row.parameter.c_str(),
                  row.unit.c_str(), row.mean_error * row.scale, row.std_error * row.scale, row.mean_sigma * row.scale,
                  row.mean_squared_z, 100 * row.within_4_sigma);
    os << buf;
  }
  return os.str();
}

namespace {
// The "parameters" array of study.json and model-study.json.
void WriteStudyRows(JsonWriter& w, const std::vector<StudyRow>& rows) {
  w.Key("parameters").BeginArray();
  for (const auto& row : rows) {
    w.BeginObject();
    w.Key("name").Value(row.parameter);
    w.Key("unit").Value(row.unit);
    w.Key("scale").Value(row.scale);
    w.Key("n").Value(row.n);
    w.Key("mean_error").Value(row.mean_error);
    w.Key("std_error").Value(row.std_error);
    w.Key("rms_error").Value(row.rms_error);
    w.Key("mean_sigma").Value(row.mean_sigma);
    w.Key("mean_squared_z").Value(row.mean_squared_z);
    w.Key("within_4_sigma").Value(row.within_4_sigma);
    w.EndObject();
  }
  w.EndArray();
}
}  // namespace

void WriteStudyJson(const StudyResult& r, const std::string& path) {
  JsonWriter w;
  w.BeginObject();
  w.Key("trials").Value(r.trials);
  w.Key("failures").Value(r.failures);
  WriteStudyRows(w, r.rows);
  w.Key("trial_results").BeginArray();
  for (const auto& t : r.trial_results) {
    w.BeginObject();
    w.Key("trial").Value(t.trial);
    w.Key("ok").Value(t.ok);
    if (!t.error.empty()) w.Key("error").Value(t.error);
    w.Key("errors").Value(t.errors);
    w.Key("sigmas").Value(t.sigmas);
    w.Key("wall_s").Value(t.wall_s);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  w.WriteFile(path);
}

void WriteStudyShardJson(const std::vector<TrialResult>& results, int trials, int index, int count,
                         const std::string& path) {
  JsonWriter w;
  w.BeginObject().Key("study_shard").BeginObject().Key("index").Value(index).Key("count").Value(count);
  w.Key("trials").Value(trials).EndObject();
  w.Key("trial_results").BeginArray();
  for (const auto& t : results) {
    w.BeginObject().Key("trial").Value(t.trial).Key("ok").Value(t.ok).Key("error").Value(t.error);
    w.Key("names").Value(t.names).Key("errors").Value(t.errors).Key("sigmas").Value(t.sigmas);
    w.Key("wall_s").Value(t.wall_s).EndObject();
  }
  w.EndArray().EndObject();
  w.WriteFile(path);
}

namespace {

std::vector<fs::path> StudyShardFiles(const std::string& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("study-shard-", 0) == 0 && e.path().extension() == ".json") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

bool HasStudyShards(const std::string& dir) { return !StudyShardFiles(dir).empty(); }

StudyResult MergeStudyShards(const std::string& dir) {
  const std::vector<fs::path> files = StudyShardFiles(dir);
  if (files.empty()) VICAL_THROW(dir << ": no study-shard-*.json here");
  int trials = -1, count = -1;
  std::set<int> shards;
  std::map<int, std::string> seen;  // trial -> file
  std::vector<TrialResult> results;
  for (const fs::path& f : files) {
    const std::string path = f.string();
    const nlohmann::json doc = ParseJsonFile(path, "a study shard");
    const JsonReader r{path};
    const auto& head = r.Key(doc, "", "study_shard");
    const int n = r.Int(r.Key(head, "/study_shard", "trials"), "/study_shard/trials");
    const int c = r.Int(r.Key(head, "/study_shard", "count"), "/study_shard/count");
    const int i = r.Int(r.Key(head, "/study_shard", "index"), "/study_shard/index");
    if (trials >= 0 && (n != trials || c != count))
      VICAL_THROW(path << ": a shard of a study of " << n << " trials in " << c << " shards, the others' of " << trials
                       << " in " << count);
    trials = n, count = c;
    shards.insert(i);
    const auto& list = r.Array(doc, "", "trial_results");
    for (size_t k = 0; k < list.size(); ++k) {
      const std::string at = "/trial_results/" + std::to_string(k);
      TrialResult t;
      t.trial = r.Int(r.Key(list[k], at, "trial"), at + "/trial");
      t.ok = r.Bool(r.Key(list[k], at, "ok"), at + "/ok");
      t.error = r.String(r.Key(list[k], at, "error"), at + "/error");
      t.names = r.Strings(r.Key(list[k], at, "names"), at + "/names");
      const Eigen::VectorXd e = r.Vector(r.Key(list[k], at, "errors"), at + "/errors");
      const Eigen::VectorXd s = r.Vector(r.Key(list[k], at, "sigmas"), at + "/sigmas");
      t.errors.assign(e.data(), e.data() + e.size());
      t.sigmas.assign(s.data(), s.data() + s.size());
      t.wall_s = r.Number(r.Key(list[k], at, "wall_s"), at + "/wall_s");
      if (const auto it = seen.find(t.trial); it != seen.end())
        VICAL_THROW(path << ": trial " << t.trial << " is also in " << it->second);
      seen[t.trial] = path;
      results.push_back(std::move(t));
    }
  }
  for (int i = 0; i < count; ++i)
    if (!shards.count(i)) VICAL_THROW(dir << ": shard " << i << " of " << count << " is missing (study-shard-" << i << "-of-" << count << ".json)");
  for (int t = 0; t < trials; ++t)
    if (!seen.count(t)) VICAL_THROW(dir << ": trial " << t << " of " << trials << " is in no shard");
  return SummarizeStudy(std::move(results), trials);
}

std::vector<PlotSection> StudyPlots(const StudyResult& r, const std::string& title) {
  PlotSection section;
  section.title = title;
  section.text = "Normalised error = (estimate - truth) / the estimator's own sigma, per trial: with consistent "
                 "sigmas it follows a unit Gaussian.";
  constexpr double kLo = -5, kHi = 5, kWidth = 0.5;
  constexpr int kBins = static_cast<int>((kHi - kLo) / kWidth);
  for (size_t p = 0; p < r.rows.size(); ++p) {
    std::vector<double> count(kBins, 0.0);
    int n = 0, outside = 0;
    for (const TrialResult& t : r.trial_results) {
      if (!t.ok || p >= t.errors.size() || !(t.sigmas[p] > 0)) continue;
      const double z = t.errors[p] / t.sigmas[p];
      ++n;
      const int b = static_cast<int>(std::floor((z - kLo) / kWidth));
      if (b >= 0 && b < kBins) count[b] += 1;
      else ++outside;
    }
    if (n == 0) continue;
    PlotSeries h, g;
    h.label = "trials";
    h.style = SeriesStyle::kSteps;
    g.label = "unit Gaussian";
    g.color = "#000000";
    g.dashed = true;
    for (int b = 0; b < kBins; ++b) {
      const double a = kLo + b * kWidth, c = a + kWidth;
      h.x.push_back(a), h.y.push_back(count[b]);
      h.x.push_back(c), h.y.push_back(count[b]);
      const double expected = n * 0.5 * (std::erf(c / std::sqrt(2.0)) - std::erf(a / std::sqrt(2.0)));
      g.x.push_back(a + 0.5 * kWidth), g.y.push_back(expected);
    }
    PlotOptions o{r.rows[p].parameter + ": normalised error", "error / sigma", "trials"};
    o.width = 450, o.height = 240;
    char caption[300];
    std::snprintf(caption, sizeof caption,
                  "%d trials in bins of %.1f sigma (%d beyond +-5 not drawn); dashed: the counts a unit Gaussian "
                  "expects. Mean squared normalised error %.3g (1 when the sigmas are consistent).",
                  n, kWidth, outside, r.rows[p].mean_squared_z);
    section.plots.push_back({"study-" + r.rows[p].parameter, {h, g}, o, caption, std::nullopt});
  }
  return section.plots.empty() ? std::vector<PlotSection>{} : std::vector<PlotSection>{section};
}

const StudyRow* ModelStudy::Row(const std::string& parameter) const {
  for (const StudyRow& r : result.rows)
    if (r.parameter == parameter) return &r;
  return nullptr;
}

std::vector<ModelStudy> RunModelStudy(const Scenario& scenario, const Profile& profile,
                                      const std::vector<std::string>& models, const PluginRegistry& registry,
                                      int trials,
                                      const std::function<void(const std::string&, const TrialResult&)>& on_trial) {
  std::vector<ModelStudy> out;
  for (const std::string& m : models) {
    ModelStudy st;
    st.imu_model = m;
    st.result = RunStudy(scenario, WithImuModel(profile, m, registry), registry, trials,
                         [&](const TrialResult& t) {
                           if (on_trial) on_trial(m, t);
                         });
    out.push_back(std::move(st));
  }
  return out;
}

std::string FormatModelStudyTable(const std::vector<ModelStudy>& studies) {
  std::ostringstream os;
  char buf[320];
  os << "per parameter: RMS error against the truth / standard deviation over the trials (repeatability)\n"
        "[mean reported sigma]\n";
  std::snprintf(buf, sizeof buf, "%-12s %6s  %-54s %-54s %-20s\n", "model", "ok", "translation x y z [mm]",
                "rotation x y z [deg]", "time shift [ms]");
  os << buf;
  for (const ModelStudy& st : studies) {
    std::snprintf(buf, sizeof buf, "%-12s %3d/%-3d", st.imu_model.c_str(), st.result.trials - st.result.failures,
                  st.result.trials);
    os << buf;
    auto cell = [&](const char* name) {
      const StudyRow* r = st.Row(name);
      if (!r) return std::string(" -");
      char c[64];
      std::snprintf(c, sizeof c, " %.3f/%.3f[%.3f]", r->rms_error * r->scale, r->std_error * r->scale,
                    r->mean_sigma * r->scale);
      return std::string(c);
    };
    os << "  " << cell("t_x") << cell("t_y") << cell("t_z") << "  " << cell("rot_x") << cell("rot_y")
       << cell("rot_z") << "  " << cell("timeshift") << "\n";
  }
  return os.str();
}

void WriteModelStudyJson(const std::vector<ModelStudy>& studies, const std::string& path) {
  JsonWriter w;
  w.BeginObject();
  w.Key("models").BeginArray();
  for (const ModelStudy& st : studies) {
    w.BeginObject();
    w.Key("imu_model").Value(st.imu_model);
    w.Key("trials").Value(st.result.trials);
    w.Key("failures").Value(st.result.failures);
    WriteStudyRows(w, st.result.rows);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  w.WriteFile(path);
}

void ScaleScenarioEffects(Scenario* sc, double s) {
  ImuIntrinsics& x = sc->imu_intrinsics;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  x.M_a = I + s * (x.M_a - I);
  x.M_g = I + s * (x.M_g - I);
  x.C_gyro_i = ExpSO3<double>(s * LogSO3(x.C_gyro_i));
  x.A *= s;
  x.r_y *= s;
  x.r_z *= s;
  for (double& d : sc->timeshifts_cam_imu_s) d *= s;
  sc->timeshift_drift *= s;
  sc->line_delay_s *= s;
  sc->target_scale = 1 + s * (sc->target_scale - 1);
  // A stale camchain: its error against the true camera scales.
  auto scale_error = [&](std::vector<double>* written, const std::vector<double>& truth) {
    for (size_t i = 0; i < written->size() && i < truth.size(); ++i) (*written)[i] = truth[i] + s * ((*written)[i] - truth[i]);
  };
  scale_error(&sc->camchain_intrinsics, sc->camera.intrinsics);
  scale_error(&sc->camchain_distortion_coeffs, sc->camera.distortion_coeffs);
}

DiscoveryStudy RunDiscoveryStudy(const Scenario& scenario, const Profile& profile, const PluginRegistry& registry,
                                 const DiscoveryOptions& options, const std::vector<std::string>& expected,
                                 const std::vector<double>& scales, int trials,
                                 const std::function<void(const DiscoveryTrial&)>& on_trial) {
  DiscoveryStudy st;
  st.expected = expected;
  const std::set<std::string> want(expected.begin(), expected.end());
  for (double scale : scales) {
    Scenario sc = scenario;
    ScaleScenarioEffects(&sc, scale);
    DiscoveryStudyRow row;
    row.scale = scale;
    row.trials = trials;
    for (int i = 0; i < trials; ++i) {
      DiscoveryTrial t;
      t.trial = i;
      t.scale = scale;
      const auto t0 = std::chrono::steady_clock::now();
      try {
        const Dataset d = Simulate(sc, registry, i, nullptr);
        const DiscoveryResult r = Discover(d, profile, registry, options, {});
        t.causes = r.causes;
        t.ok = true;
      } catch (const std::exception& e) {
        t.error = e.what();
      }
      t.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (!t.ok) {
        ++row.failures;
      } else {
        if (!t.causes.empty()) ++row.any_cause;
        if (!t.causes.empty() && want.count(t.causes.front())) ++row.first_expected;
        if (std::set<std::string>(t.causes.begin(), t.causes.end()) == want) ++row.exactly_expected;
      }
      if (on_trial) on_trial(t);
      st.trials.push_back(std::move(t));
    }
    st.rows.push_back(row);
  }
  return st;
}

std::string FormatDiscoveryStudy(const DiscoveryStudy& st) {
  std::ostringstream os;
  os << "expected causes: [";
  for (size_t i = 0; i < st.expected.size(); ++i) os << (i ? ", " : "") << st.expected[i];
  os << "]\n";
  char buf[256];
  std::snprintf(buf, sizeof buf, "%8s %7s %9s %12s %16s %18s\n", "scale", "trials", "failures", "any cause",
                "first expected", "exactly expected");
  os << buf;
  for (const auto& r : st.rows) {
    const int n = std::max(1, r.trials - r.failures);
    std::snprintf(buf, sizeof buf, "%8.3f %7d %9d %11.0f%% %15.0f%% %17.0f%%\n", r.scale, r.trials, r.failures,
                  100.0 * r.any_cause / n, 100.0 * r.first_expected / n, 100.0 * r.exactly_expected / n);
    os << buf;
  }
  return os.str();
}

void WriteDiscoveryStudyJson(const DiscoveryStudy& st, const std::string& path) {
  JsonWriter w;
  w.BeginObject();
  w.Key("expected").Value(st.expected);
  w.Key("rows").BeginArray();
  for (const auto& r : st.rows) {
    w.BeginObject();
    w.Key("scale").Value(r.scale);
    w.Key("trials").Value(r.trials);
    w.Key("failures").Value(r.failures);
    w.Key("any_cause").Value(r.any_cause);
    w.Key("first_expected").Value(r.first_expected);
    w.Key("exactly_expected").Value(r.exactly_expected);
    w.EndObject();
  }
  w.EndArray();
  w.Key("trials").BeginArray();
  for (const auto& t : st.trials) {
    w.BeginObject();
    w.Key("trial").Value(t.trial);
    w.Key("scale").Value(t.scale);
    w.Key("ok").Value(t.ok);
    if (!t.error.empty()) w.Key("error").Value(t.error);
    w.Key("causes").Value(t.causes);
    w.Key("wall_s").Value(t.wall_s);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  w.WriteFile(path);
}

}  // namespace vical

#include "core/pipeline/compare.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <filesystem>

#include "core/io/json_writer.h"
#include "core/pipeline/model_space.h"
#include "core/pipeline/report_html.h"
#include "core/util/atomic_file.h"

namespace vical {

Profile WithImuModel(const Profile& profile, const std::string& imu_model, const PluginRegistry& registry) {
  Profile p = profile;
  p.model.imu_model = imu_model;
  p.model.imu_effects = registry.CreateImuModel(imu_model)->effects();
  // The profile's effects of the sensor plugins' streams and of the camera error stay (the
  // direct error's exposure-time, the corners' rolling-shutter): the comparison is of IMU models.
  const std::set<std::string> sensor_effects = SensorPluginEffects(registry);
  const std::vector<std::string> camera = registry.CreateCameraError(profile.model.camera_error)->effects();
  const std::set<std::string> camera_effects(camera.begin(), camera.end());
  for (const auto& list : {profile.model.imu_effects, profile.model.sensor_effects, profile.model.camera_effects})
    for (const auto& e : list) {
      const std::string base = SplitEffectName(e).second;
      if ((sensor_effects.count(base) || camera_effects.count(base)) &&
          std::find(p.model.imu_effects.begin(), p.model.imu_effects.end(), e) == p.model.imu_effects.end())
        p.model.imu_effects.push_back(e);
    }
  p.model.camera_effects.clear();  // ResolveEffects sorts them out again
  return p;
}

double RelativeNeg2LogLikelihood(double final_cost, const std::vector<CalibrationReport::NoiseLevel>& levels, bool used,
                                 int* num_noise_levels) {
  double value = 2.0 * final_cost;
  int n = 0;
  if (used) {
    for (const auto& l : levels) {
      value += l.components * std::log((l.estimated * l.estimated) / (l.assumed * l.assumed));
      ++n;
    }
  }
  if (num_noise_levels) *num_noise_levels = n;
  return value;
}

double RelativeNeg2LogLikelihood(const CalibrationReport& report, int* num_noise_levels) {
  return RelativeNeg2LogLikelihood(report.solver.final_cost, report.noise_levels, report.noise_levels_used,
                                   num_noise_levels);
}

ModelComparison CompareModels(const Dataset& dataset, const Profile& profile, const std::vector<std::string>& models,
                              const PluginRegistry& registry, const RunCallbacks& cb, bool with_plots) {
  ModelComparison out;
  for (const std::string& m : models) {
    const Profile p = WithImuModel(profile, m, registry);
    if (cb.progress) cb.progress({"compare", 0.0, "model " + m});
    ModelComparisonRow row;
    row.imu_model = m;
    row.report = CalibrateDataset(dataset, p, registry, cb, with_plots);
    row.num_parameters = row.report.solver.num_parameters;
    for (const auto& [kind, st] : row.report.residuals)
      row.num_measurements += st.components;
    row.neg2_log_likelihood = RelativeNeg2LogLikelihood(row.report, &row.num_noise_levels);
    const int k = row.num_parameters + row.num_noise_levels;
    row.aic = row.neg2_log_likelihood + 2.0 * k;
    row.bic = row.neg2_log_likelihood + k * std::log(static_cast<double>(row.num_measurements));
    out.rows.push_back(std::move(row));
  }
  return out;
}

namespace {
double Rms(const CalibrationReport& r, const char* kind) {
  const auto it = r.residuals.find(kind);
  return it == r.residuals.end() ? NAN : it->second.rms;
}
}  // namespace

std::string FormatComparisonTable(const ModelComparison& c) {
  std::ostringstream os;
  char buf[512];
  std::snprintf(buf, sizeof buf, "%-12s %12s %14s %16s %10s %10s %7s %14s %14s %22s %18s %9s\n", "model", "final cost",
                "-2 ln L", "camera RMS", "gyro rad/s", "acc m/s^2", "params", "AIC", "BIC", "sigma t [mm]", "sigma rot [deg]",
                "sigma d [ms]");
  os << buf;
  for (const auto& row : c.rows) {
    const auto& r = row.report;
    // The camera error's residual in its own unit: corners in pixels, the direct error in grey levels.
    const bool direct = r.residuals.count("direct") > 0;
    std::snprintf(buf, sizeof buf,
                  "%-12s %12.1f %14.1f %9.4f %-6s %10.6f %10.6f %7d %14.1f %14.1f %6.3f %6.3f %6.3f   %5.4f %5.4f %5.4f %9.5f\n",
                  row.imu_model.c_str(), r.solver.final_cost, row.neg2_log_likelihood,
                  Rms(r, direct ? "direct" : "reprojection"), direct ? "levels" : "px", Rms(r, "gyroscope"),
                  Rms(r, "accelerometer"), row.num_parameters, row.aic, row.bic, r.sigma_translation_m.x() * 1e3,
                  r.sigma_translation_m.y() * 1e3, r.sigma_translation_m.z() * 1e3,
                  r.sigma_rotation_rad.x() * 180 / M_PI, r.sigma_rotation_rad.y() * 180 / M_PI,
                  r.sigma_rotation_rad.z() * 180 / M_PI, r.sigma_timeshift_s * 1e3);
    os << buf;
  }
  os << "\nestimated intrinsics (value +- sigma):\n";
  for (const auto& row : c.rows) {
    for (const auto& p : row.report.parameters) {
      if (p.name.rfind("imu.", 0) != 0) continue;
      os << "  " << row.imu_model << " " << p.name << ":";
      for (int i = 0; i < p.value.size(); ++i) {
        std::snprintf(buf, sizeof buf, " %.6g", p.value[i]);
        os << buf;
      }
      os << "  +-";
      for (int i = 0; i < p.sigma.size(); ++i) {
        std::snprintf(buf, sizeof buf, " %.2g", p.sigma[i]);
        os << buf;
      }
      os << "\n";
    }
  }
  return os.str();
}

void WriteComparisonJson(const ModelComparison& c, const std::string& path) {
  JsonWriter w;
  w.BeginObject();
  w.Key("models").BeginArray();
  for (const auto& row : c.rows) {
    const auto& r = row.report;
    w.BeginObject();
    w.Key("imu_model").Value(row.imu_model);
    w.Key("camera_error").Value(r.camera_error);
    w.Key("effects").Value(r.effects);
    w.Key("final_cost").Value(r.solver.final_cost);
    w.Key("converged").Value(r.solver.converged);
    w.Key("residual_rms").BeginObject();
    w.Key("reprojection_px").Value(Rms(r, "reprojection"));
    if (r.residuals.count("direct")) w.Key("direct_levels").Value(Rms(r, "direct"));
    w.Key("gyro_rad_s").Value(Rms(r, "gyroscope"));
    w.Key("accel_m_s2").Value(Rms(r, "accelerometer"));
    w.EndObject();
    w.Key("num_parameters").Value(row.num_parameters);
    w.Key("num_measurements").Value(static_cast<long long>(row.num_measurements));
    w.Key("neg2_log_likelihood").Value(row.neg2_log_likelihood);
    w.Key("num_noise_levels").Value(row.num_noise_levels);
    w.Key("aic").Value(row.aic);
    w.Key("bic").Value(row.bic);
    WriteExtrinsicsJson(w, r);
    WriteParametersJson(w, r.parameters);
    w.Key("wall_s").Value(r.total_wall_s);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  w.WriteFile(path);
}

void WriteComparisonOutputs(const ModelComparison& c, const std::string& out_dir) {
  const std::filesystem::path out(out_dir);
  std::filesystem::create_directories(out);
  // Each fit's folder before the table that lists it: a reader of comparison.json finds them.
  for (const auto& row : c.rows) WriteCalibrationOutputs(row.report, (out / row.imu_model).string());
  WriteComparisonJson(c, (out / "comparison.json").string());
  WriteFileAtomically((out / "comparison.txt").string(), FormatComparisonTable(c));
  WriteHtmlReport(out.string());
}

}  // namespace vical

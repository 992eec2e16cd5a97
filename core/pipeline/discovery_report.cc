#include "core/pipeline/discovery_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <filesystem>

#include "core/diagnostics/residual_report.h"
#include "core/io/json_writer.h"
#include "core/pipeline/plots_json.h"
#include "core/pipeline/report_html.h"
#include "core/util/atomic_file.h"

namespace vical {

namespace {

void WriteSigma(JsonWriter& w, const ModelSnapshot& s) {
  w.BeginObject();
  w.Key("T_cam_imu_translation_m").Value(Eigen::MatrixXd(s.sigma_translation_m));
  w.Key("T_cam_imu_rotation_rad").Value(Eigen::MatrixXd(s.sigma_rotation_rad));
  w.Key("timeshift_cam_imu_s").Value(s.sigma_timeshift_s);
  w.EndObject();
}

void WriteConsistencyChecks(JsonWriter& w, const std::vector<ConsistencyCheck>& checks) {
  w.BeginArray();
  for (const ConsistencyCheck& c : checks) {
    w.BeginObject();
    w.Key("subject").Value(c.subject);
    w.Key("partition").Value(c.partition);
    w.Key("parts").Value(c.parts);
    w.Key("variables").Value(c.variables);
    w.Key("tested").Value(c.split.ok);
    if (c.split.ok) {
      w.Key("statistic").Value(c.split.statistic);
      w.Key("dof").Value(c.split.dof);
      w.Key("log10_p_value").Value(c.log10_p);
      w.Key("log10_p_adjusted").Value(c.log10_p_adjusted);
      w.Key("difference").BeginArray();
      for (const auto& d : c.split.difference) w.Value(Eigen::MatrixXd(d));
      w.EndArray();
      w.Key("difference_sigma").BeginArray();
      for (const auto& d : c.split.sigma) w.Value(Eigen::MatrixXd(d));
      w.EndArray();
    } else {
      w.Key("message").Value(c.split.message);
    }
    w.Key("consistent").Value(c.consistent);
    w.Key("description").Value(c.description);
    w.EndObject();
  }
  w.EndArray();
}

void WriteModel(JsonWriter& w, const ModelSnapshot& s) {
  w.BeginObject();
  w.Key("imu_model").Value(s.imu_model);
  w.Key("camera_error").Value(s.camera_error);
  w.Key("effects").Value(s.effects);
  w.EndObject();
}

void WriteStep(JsonWriter& w, const DiscoveryStep& st) {
  w.BeginObject();
  w.Key("model");
  WriteModel(w, st.model);
  w.Key("cost").Value(st.model.cost);
  w.Key("bic").Value(st.model.bic);
  w.Key("num_parameters").Value(st.model.num_parameters);
  w.Key("residuals");
  WriteResidualsJson(w, st.model.residuals);
  w.Key("T_cam_imu").Value(Eigen::MatrixXd(st.model.T_cam_imu.Matrix()));
  w.Key("timeshift_cam_imu").Value(st.model.timeshift_cam_imu_s);
  w.Key("sigma");
  WriteSigma(w, st.model);
  w.Key("candidates").BeginArray();
  for (const ScoreTestResult& c : st.candidates) {
    w.BeginObject();
    w.Key("effect").Value(c.effect);
    w.Key("statistic").Value(c.statistic);
    w.Key("dof").Value(c.dof);
    w.Key("p_value").Value(std::pow(10.0, c.log10_p));
    w.Key("log10_p_value").Value(c.log10_p);
    w.Key("log10_p_adjusted").Value(c.log10_p_adjusted);
    w.Key("predicted_gain").Value(c.predicted_gain);
    w.Key("predicted_step").BeginObject();
    for (const auto& [v, d] : c.predicted_step) w.Key(v).Value(Eigen::MatrixXd(d));
    w.EndObject();
    w.Key("predicted_step_sigma").BeginObject();
    for (const auto& [v, d] : c.step_sigma) w.Key(v).Value(Eigen::MatrixXd(d));
    w.EndObject();
    w.EndObject();
  }
  w.EndArray();
  w.Key("accepted");
  if (st.accepted.empty()) w.Null();
  else w.Value(st.accepted);
  w.Key("decision").Value(st.decision);
  w.Key("ambiguous_with").BeginArray();
  for (const auto& a : st.ambiguous) {
    w.BeginObject();
    w.Key("effect").Value(a.effect);
    w.Key("canonical_correlation").Value(a.overlap);
    w.Key("statistic").Value(a.statistic);
    w.EndObject();
  }
  w.EndArray();
  w.Key("refused_candidates").BeginArray();
  for (const auto& x : st.refused_candidates) {
    w.BeginObject();
    w.Key("effect").Value(x.effect);
    w.Key("reason").Value(x.reason);
    w.EndObject();
  }
  w.EndArray();
  w.Key("consistency_checks").BeginObject();
  for (const auto& [effect, checks] : st.prechecks) {
    w.Key(effect);
    WriteConsistencyChecks(w, checks);
  }
  w.EndObject();
  if (st.has_gain) {
    w.Key("acceptance_checks").BeginObject();
    w.Key("passed").Value(st.acceptance.passed);
    w.Key("predicted_gain").Value(st.acceptance.predicted_gain);
    w.Key("measured_gain").Value(st.acceptance.measured_gain);
    w.Key("gain_agrees").Value(st.acceptance.gain_agrees);
    w.Key("bic_improves").Value(st.acceptance.bic_improves);
    w.Key("consistency");
    WriteConsistencyChecks(w, st.acceptance.consistency);
    w.Key("reason").Value(st.acceptance.reason);
    w.EndObject();
  }
  w.Key("residual_analysis");
  WriteResidualAnalysisJson(w, st.analysis);
  if (st.has_gain) {
    w.Key("measured_gain").BeginObject();
    w.Key("delta_cost").Value(st.delta_cost);
    w.Key("delta_bic").Value(st.delta_bic);
    w.Key("rms_before");
    WriteResidualsJson(w, st.model.residuals);
    w.Key("rms_after");
    WriteResidualsJson(w, st.after.residuals);
    w.Key("sigma_before");
    WriteSigma(w, st.model);
    w.Key("sigma_after");
    WriteSigma(w, st.after);
    w.EndObject();
  }
  w.Key("wall_s").BeginObject();
  for (const auto& [stage, t] : st.wall_s) w.Key(stage).Value(t);
  w.EndObject();
  w.EndObject();
}

}  // namespace

std::string DiscoveryStepJson(const DiscoveryStep& step) {
  JsonWriter w;
  WriteStep(w, step);
  return w.str();
}

PlotSection DiscoveryStepPlots(const DiscoveryStep& step, int k) {
  return {"Step " + std::to_string(k + 1), "The residuals of the model tested at this step.", ResidualPlots(step.analysis)};
}

void WriteDiscoveryJson(const DiscoveryResult& r, const std::string& path) {
  JsonWriter w;
  w.BeginObject();
  w.Key("steps").BeginArray();
  for (const DiscoveryStep& st : r.steps) WriteStep(w, st);
  w.EndArray();
  w.Key("causes").Value(r.causes);
  w.Key("unexplained").BeginArray();
  for (const UnexplainedFinding& u : r.unexplained) {
    w.BeginObject();
    w.Key("sensor").Value(u.sensor);
    w.Key("signature").Value(u.signature);
    w.Key("log10_p_value").Value(u.log10_p);
    w.EndObject();
  }
  w.EndArray();
  w.Key("structure_checks");
  WriteConsistencyChecks(w, r.structure_checks);
  w.Key("cause_checks").BeginObject();
  for (const auto& [effect, checks] : r.cause_checks) {
    w.Key(effect);
    WriteConsistencyChecks(w, checks);
  }
  w.EndObject();
  w.Key("refused").BeginArray();
  for (const auto& x : r.refused) {
    w.BeginObject();
    w.Key("effect").Value(x.effect);
    w.Key("reason").Value(x.reason);
    w.EndObject();
  }
  w.EndArray();
  if (!r.certification.empty()) w.Key("certification").Value(r.certification);
  w.Key("other_findings");
  WriteResidualFindingsJson(w, r.final_analysis.findings);
  w.Key("wall_s").Value(r.wall_s);
  w.Key("start_fit_wall_s").Value(r.start_fit_wall_s);
  w.Key("final_fit_wall_s").Value(r.final_fit_wall_s);
  w.Key("final_noise_wall_s").Value(r.final_noise_wall_s);
  // The levels the steps were weighted with; the final model's are in final.noise_levels.
  w.Key("start_noise_levels").BeginObject();
  for (const auto& n : r.start_noise_levels) {
    w.Key(n.kind).BeginObject();
    w.Key("estimated").Value(n.estimated);
    w.Key("assumed").Value(n.assumed);
    w.Key("unit").Value(n.unit);
    w.EndObject();
  }
  w.EndObject();
  w.Key("final");
  WriteResultsJsonObject(w, r.final_report);
  w.EndObject();
  w.WriteFile(path);
}

namespace {

double Rms(const ModelSnapshot& s, const char* kind) {
  const auto it = s.residuals.find(kind);
  return it == s.residuals.end() ? NAN : it->second.rms;
}

std::string Number3(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}

std::string Percent(double before, double after) {
  char b[64];
  std::snprintf(b, sizeof b, "%+.1f %%", 100.0 * (after - before) / before);
  return b;
}

}  // namespace

std::string FormatDiscoverySummary(const DiscoveryResult& r) {
  std::ostringstream os;
  char buf[512];
  os << "vical model discovery\n";
  if (r.causes.empty() && r.unexplained.empty()) {
    os << "The starting model explains the data: no candidate effect is significant.\n";
  } else if (r.causes.empty()) {
    os << "No cause found, and the data are not explained: see \"Unexplained\" below.\n";
  } else {
    os << "Causes found, in order:";
    for (size_t i = 0; i < r.causes.size(); ++i) os << (i ? ", " : " ") << r.causes[i];
    os << "\n";
  }
  for (size_t i = 0; i < r.steps.size(); ++i) {
    const DiscoveryStep& st = r.steps[i];
    os << "\nStep " << i + 1 << ": model " << st.model.imu_model << " [";
    for (size_t k = 0; k < st.model.effects.size(); ++k) os << (k ? ", " : "") << st.model.effects[k];
    std::snprintf(buf, sizeof buf, "], cost %.1f, BIC %.1f\n", st.model.cost, st.model.bic);
    os << buf;
    std::snprintf(buf, sizeof buf, "  %-26s %10s %4s %12s %12s %14s\n", "candidate", "statistic", "dof", "log10 p",
                  "log10 p adj", "pred. gain");
    os << buf;
    for (const auto& c : st.candidates) {
      std::snprintf(buf, sizeof buf, "  %-26s %10.1f %4d %12.2f %12.2f %14.1f%s\n", c.effect.c_str(), c.statistic, c.dof,
                    c.log10_p, c.log10_p_adjusted, c.predicted_gain, c.effect == st.accepted ? "  <- accepted" : "");
      os << buf;
    }
    os << "  " << st.decision << "\n";
    os << "  time:";
    for (const auto& [stage, t] : st.wall_s) {
      std::snprintf(buf, sizeof buf, " %s %.1f s", stage.c_str(), t);
      os << buf;
    }
    if (st.has_gain) os << " (" << st.refit_iterations << " iterations, " << st.refit_method << ")";
    os << "\n";
    if (st.has_gain) {
      os << "  checks: predicted gain " << Number3(st.acceptance.predicted_gain) << ", measured "
         << Number3(st.acceptance.measured_gain) << (st.acceptance.gain_agrees ? " (agree)" : " (DISAGREE)") << ", BIC "
         << (st.acceptance.bic_improves ? "improves" : "WORSE") << "\n";
      for (const ConsistencyCheck& c : st.acceptance.consistency)
        os << "    " << (c.consistent ? "consistent   " : "INCONSISTENT ") << c.partition << ": " << c.description << "\n";
    }
    if (st.has_gain) {
      const auto it = r.effect_info.find(st.accepted);
      for (const char* sensor : {"gyroscope", "accelerometer"}) {
        const std::string c = DescribeCorrelations(st.analysis, sensor);
        if (!c.empty()) os << "  Evidence: " << c << "\n";
      }
      if (it != r.effect_info.end())
        os << "  Diagnosis: " << st.accepted << " (" << it->second.signature << "); modelling "
           << it->second.parameters << "\n";
      std::snprintf(buf, sizeof buf, "  measured gain: cost %.1f -> %.1f (%.1f), BIC %.1f -> %.1f\n", st.model.cost,
                    st.after.cost, st.delta_cost, st.model.bic, st.after.bic);
      os << buf;
      // The reference camera's and IMU's, then every other kind (a rig's further sensors', a sensor
      // plugin's stream's: "mag0.magnetometer").
      std::vector<std::string> kinds = {"reprojection", "gyroscope", "accelerometer"};
      for (const auto& [kind, stats] : st.model.residuals)
        if (std::find(kinds.begin(), kinds.end(), kind) == kinds.end()) kinds.push_back(kind);
      for (const std::string& kind : kinds) {
        const double b = Rms(st.model, kind.c_str()), a = Rms(st.after, kind.c_str());
        std::snprintf(buf, sizeof buf, "    %-13s RMS %.6g -> %.6g (%s)\n", kind.c_str(), b, a, Percent(b, a).c_str());
        os << buf;
      }
      std::snprintf(buf, sizeof buf, "    translation sigma [mm] %.3f %.3f %.3f -> %.3f %.3f %.3f\n",
                    1e3 * st.model.sigma_translation_m.x(), 1e3 * st.model.sigma_translation_m.y(),
                    1e3 * st.model.sigma_translation_m.z(), 1e3 * st.after.sigma_translation_m.x(),
                    1e3 * st.after.sigma_translation_m.y(), 1e3 * st.after.sigma_translation_m.z());
      os << buf;
    }
  }
  if (!r.cause_checks.empty()) {
    os << "\nCertification: every accepted effect fitted on parts of the recording, the others free\n";
    for (const auto& [effect, checks] : r.cause_checks) {
      const bool ok = std::all_of(checks.begin(), checks.end(), [](const ConsistencyCheck& c) { return c.consistent; });
      os << "  " << effect << ": " << (ok ? "the same in every part" : "NOT the same in every part: refused") << "\n";
      for (const ConsistencyCheck& c : checks)
        os << "    " << (c.consistent ? "consistent   " : "INCONSISTENT ") << c.partition << ": " << c.description << "\n";
    }
  }
  if (!r.certification.empty()) os << "\n" << r.certification << "\n";
  if (!r.start_noise_levels.empty()) {
    os << "\nNoise levels from the data (estimated over assumed), at the starting model (the steps' weights)";
    os << (r.final_noise_wall_s > 0 ? " and at the final model (its sigmas):\n" : ":\n");
    for (const auto& n : r.start_noise_levels) {
      std::snprintf(buf, sizeof buf, "  %-13s %.3f", n.kind.c_str(), n.estimated / n.assumed);
      os << buf;
      for (const auto& f : r.final_report.noise_levels)
        if (f.kind == n.kind && r.final_noise_wall_s > 0) {
          std::snprintf(buf, sizeof buf, " -> %.3f", f.estimated / f.assumed);
          os << buf;
        }
      os << "\n";
    }
  }
  if (!r.unexplained.empty()) {
    os << "\nUnexplained (structure no accepted effect explains):\n";
    for (const auto& u : r.unexplained) os << "  " << u.sensor << ": " << u.signature << "\n";
  }
  if (!r.final_analysis.findings.empty()) {
    os << "\nOther findings (not model extensions), final model:\n";
    for (const auto& f : r.final_analysis.findings) os << "  " << f.cause << " (" << f.sensor << "): " << f.detail << "\n";
  }
  std::snprintf(buf, sizeof buf,
                "\nwall time %.1f s (starting fit %.1f s, certifying the causes %.1f s, structure checks %.1f s, "
                "converging the final model %.1f s%s%s, its noise levels %.1f s)\n",
                r.wall_s, r.start_fit_wall_s, r.certification_wall_s, r.structure_checks_wall_s, r.final_fit_wall_s,
                r.final_fit_method.empty() ? "" : ", ", r.final_fit_method.c_str(), r.final_noise_wall_s);
  os << buf;
  return os.str();
}

void WriteDiscoveryOutputs(const DiscoveryResult& r, const std::string& out_dir) {
  const std::filesystem::path out(out_dir), plots = out / "plots";
  std::filesystem::create_directories(plots);
  WriteCalibrationOutputs(r.final_report, (out / "final").string());
  if (!r.steps.empty()) WriteResidualPlots(r.steps.front().analysis, plots.string(), "start");
  WriteResidualPlots(r.final_analysis, plots.string(), "final");
  for (size_t k = 0; k < r.steps.size(); ++k)
    WritePlotsJson({DiscoveryStepPlots(r.steps[k], static_cast<int>(k))},
                   (plots / ("step-" + std::to_string(k + 1) + ".json")).string());
  WritePlotsJson({{"The final model", "The residuals once the causes found are modelled.",
                   ResidualPlots(r.final_analysis)}},
                 (plots / "final.json").string());
  // The report's before/after plots: the starting model's residuals and the final model's.
  std::vector<PlotSection> before_after;
  if (!r.steps.empty())
    before_after.push_back({"Before: the starting model", "The residuals of the model discovery started from.",
                            ResidualPlots(r.steps.front().analysis)});
  before_after.push_back({"After: the final model", "The residuals once the causes found are modelled.",
                          ResidualPlots(r.final_analysis)});
  WritePlotsJson(before_after, (out / "plots.json").string());
  WriteFileAtomically((out / "discovery.txt").string(), FormatDiscoverySummary(r));
  // discovery.json last: a folder with it is complete.
  WriteDiscoveryJson(r, (out / "discovery.json").string());
  WriteHtmlReport(out.string());
}

}  // namespace vical

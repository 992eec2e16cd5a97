#include "core/pipeline/run_files.h"

#include "core/pipeline/json_reader.h"

namespace vical {
using nlohmann::json;

namespace {

// A number that files written by older versions lack: NaN when absent.
double OptionalNumber(const JsonReader& r, const json& obj, const std::string& at, const char* key) {
  const auto it = obj.find(key);
  return it == obj.end() ? NAN : r.Number(*it, at + "/" + key);
}

}  // namespace

ComparisonFile ReadComparisonJson(const std::string& path) {
  const json doc = ParseJsonFile(path, "comparison.json");
  const JsonReader r{path};
  ComparisonFile f;
  const json& models = r.Array(doc, "", "models");
  for (size_t i = 0; i < models.size(); ++i) {
    const std::string at = "/models/" + std::to_string(i);
    const json& m = models[i];
    ComparedFit fit;
    fit.imu_model = r.String(r.Key(m, at, "imu_model"), at + "/imu_model");
    if (m.is_object() && m.contains("camera_error"))
      fit.camera_error = r.String(m["camera_error"], at + "/camera_error");
    fit.effects = r.Strings(r.Key(m, at, "effects"), at + "/effects");
    fit.final_cost = r.Number(r.Key(m, at, "final_cost"), at + "/final_cost");
    fit.converged = r.Bool(r.Key(m, at, "converged"), at + "/converged");
    const std::string rms_at = at + "/residual_rms";
    const json& rms = r.Key(m, at, "residual_rms");
    fit.reprojection_px_rms = r.Number(r.Key(rms, rms_at, "reprojection_px"), rms_at + "/reprojection_px");
    fit.gyro_rad_s_rms = r.Number(r.Key(rms, rms_at, "gyro_rad_s"), rms_at + "/gyro_rad_s");
    fit.accel_m_s2_rms = r.Number(r.Key(rms, rms_at, "accel_m_s2"), rms_at + "/accel_m_s2");
    fit.num_parameters = r.Int(r.Key(m, at, "num_parameters"), at + "/num_parameters");
    const json& n = r.Key(m, at, "num_measurements");
    if (!n.is_number_integer()) r.Fail(at + "/num_measurements", "expected an integer");
    fit.num_measurements = n.get<long long>();
    fit.neg2_log_likelihood = OptionalNumber(r, m, at, "neg2_log_likelihood");
    fit.aic = r.Number(r.Key(m, at, "aic"), at + "/aic");
    fit.bic = r.Number(r.Key(m, at, "bic"), at + "/bic");
    fit.T_cam_imu = ReadRigidTransform(r, m, at, "T_cam_imu");
    ReadExtrinsicsSigmas(r, m, at, &fit.timeshift_cam_imu_s, &fit.sigma_translation_m, &fit.sigma_rotation_rad,
                         &fit.sigma_timeshift_s);
    fit.parameters = ReadParameters(r, m, at);
    fit.wall_s = OptionalNumber(r, m, at, "wall_s");
    f.models.push_back(std::move(fit));
  }
  return f;
}

DiscoveryFile ReadDiscoveryJson(const std::string& path) {
  const json doc = ParseJsonFile(path, "discovery.json");
  const JsonReader r{path};
  DiscoveryFile f;
  const json& steps = r.Array(doc, "", "steps");
  for (size_t i = 0; i < steps.size(); ++i) {
    const std::string at = "/steps/" + std::to_string(i);
    const json& s = steps[i];
    DiscoveryFileStep st;
    const json& model = r.Key(s, at, "model");
    st.imu_model = r.String(r.Key(model, at + "/model", "imu_model"), at + "/model/imu_model");
    st.camera_error = r.String(r.Key(model, at + "/model", "camera_error"), at + "/model/camera_error");
    st.effects = r.Strings(r.Key(model, at + "/model", "effects"), at + "/model/effects");
    st.cost = r.Number(r.Key(s, at, "cost"), at + "/cost");
    st.bic = r.Number(r.Key(s, at, "bic"), at + "/bic");
    st.num_parameters = r.Int(r.Key(s, at, "num_parameters"), at + "/num_parameters");
    st.residuals = ReadNumbers(r, r.Key(s, at, "residuals"), at + "/residuals");
    st.T_cam_imu = ReadRigidTransform(r, s, at, "T_cam_imu");
    ReadExtrinsicsSigmas(r, s, at, &st.timeshift_cam_imu_s, &st.sigma_translation_m, &st.sigma_rotation_rad,
                         &st.sigma_timeshift_s);
    const json& candidates = r.Array(s, at, "candidates");
    for (size_t k = 0; k < candidates.size(); ++k) {
      const std::string c_at = at + "/candidates/" + std::to_string(k);
      const json& c = candidates[k];
      DiscoveryFileStep::Candidate cand;
      cand.effect = r.String(r.Key(c, c_at, "effect"), c_at + "/effect");
      cand.statistic = r.Number(r.Key(c, c_at, "statistic"), c_at + "/statistic");
      cand.dof = r.Int(r.Key(c, c_at, "dof"), c_at + "/dof");
      cand.p_value = r.Number(r.Key(c, c_at, "p_value"), c_at + "/p_value");
      cand.log10_p = r.Number(r.Key(c, c_at, "log10_p_value"), c_at + "/log10_p_value");
      cand.log10_p_adjusted = r.Number(r.Key(c, c_at, "log10_p_adjusted"), c_at + "/log10_p_adjusted");
      cand.predicted_gain = r.Number(r.Key(c, c_at, "predicted_gain"), c_at + "/predicted_gain");
      st.candidates.push_back(std::move(cand));
    }
    const json& accepted = r.Key(s, at, "accepted");
    if (!accepted.is_null()) st.accepted = r.String(accepted, at + "/accepted");
    st.decision = r.String(r.Key(s, at, "decision"), at + "/decision");
    st.has_gain = s.contains("measured_gain");
    if (st.has_gain) {
      const std::string g_at = at + "/measured_gain";
      const json& g = s["measured_gain"];
      st.delta_cost = r.Number(r.Key(g, g_at, "delta_cost"), g_at + "/delta_cost");
      st.delta_bic = r.Number(r.Key(g, g_at, "delta_bic"), g_at + "/delta_bic");
      st.rms_before = ReadNumbers(r, r.Key(g, g_at, "rms_before"), g_at + "/rms_before");
      st.rms_after = ReadNumbers(r, r.Key(g, g_at, "rms_after"), g_at + "/rms_after");
    }
    f.steps.push_back(std::move(st));
  }
  f.causes = r.Strings(r.Key(doc, "", "causes"), "/causes");
  const json& unexplained = r.Array(doc, "", "unexplained");
  for (size_t i = 0; i < unexplained.size(); ++i) {
    const std::string at = "/unexplained/" + std::to_string(i);
    const json& u = unexplained[i];
    f.unexplained.push_back({r.String(r.Key(u, at, "sensor"), at + "/sensor"),
                             r.String(r.Key(u, at, "signature"), at + "/signature"),
                             r.Number(r.Key(u, at, "log10_p_value"), at + "/log10_p_value")});
  }
  f.wall_s = OptionalNumber(r, doc, "", "wall_s");
  return f;
}

}  // namespace vical

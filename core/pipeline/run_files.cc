#include "core/pipeline/run_files.h"

#include <algorithm>

#include "core/pipeline/json_reader.h"

namespace vical {
using nlohmann::json;

namespace {

// A number that files written by older versions lack: NaN when absent.
double OptionalNumber(const JsonReader& r, const json& obj, const std::string& at, const char* key) {
  const auto it = obj.find(key);
  return it == obj.end() ? NAN : r.Number(*it, at + "/" + key);
}

// A "steps" entry at `at`.
DiscoveryFileStep ReadStep(const JsonReader& r, const json& s, const std::string& at) {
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
  return st;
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
    fit.direct_levels_rms = OptionalNumber(r, rms, rms_at, "direct_levels");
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

DiscoveryFileStep ReadDiscoveryStepJson(const std::string& text, const std::string& what) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {
    VICAL_THROW(what << ": not JSON (" << e.what() << ")");
  }
  return ReadStep(JsonReader{what}, doc, "");
}

DiscoveryFile ReadDiscoveryJson(const std::string& path) {
  const json doc = ParseJsonFile(path, "discovery.json");
  const JsonReader r{path};
  DiscoveryFile f;
  const json& steps = r.Array(doc, "", "steps");
  for (size_t i = 0; i < steps.size(); ++i) {
    const std::string at = "/steps/" + std::to_string(i);
    const json& s = steps[i];
    f.steps.push_back(ReadStep(r, s, at));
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

CoverageFile ReadCoverageJson(const std::string& path) {
  const json doc = ParseJsonFile(path, "coverage.json");
  const JsonReader r{path};
  CoverageFile f;
  f.dataset = r.String(r.Key(doc, "", "dataset"), "/dataset");
  f.target = r.String(r.Key(doc, "", "target"), "/target");
  const json& cameras = r.Array(doc, "", "cameras");
  auto counts = [&](const json& obj, const std::string& at, const char* key) {
    const json& a = r.Array(obj, at, key);
    std::vector<int> out;
    out.reserve(a.size());
    for (size_t i = 0; i < a.size(); ++i) {
      out.push_back(r.Int(a[i], at + "/" + key + "/" + std::to_string(i)));
      if (out.back() < 0) r.Fail(at + "/" + key + "/" + std::to_string(i), "a count must not be negative");
    }
    return out;
  };
  for (size_t i = 0; i < cameras.size(); ++i) {
    const std::string at = "/cameras/" + std::to_string(i);
    const json& c = cameras[i];
    CameraCoverage cov;
    cov.camera = r.String(r.Key(c, at, "camera"), at + "/camera");
    const json& res = r.Array(c, at, "resolution");
    if (res.size() != 2) r.Fail(at + "/resolution", "expected [width, height]");
    cov.width = r.Int(res[0], at + "/resolution/0");
    cov.height = r.Int(res[1], at + "/resolution/1");
    if (cov.width < 0 || cov.height < 0) r.Fail(at + "/resolution", "width and height must not be negative");
    cov.frames = r.Int(r.Key(c, at, "frames"), at + "/frames");
    cov.frames_with_target = r.Int(r.Key(c, at, "frames_with_target"), at + "/frames_with_target");
    cov.frames_with_pose = r.Int(r.Key(c, at, "frames_with_pose"), at + "/frames_with_pose");
    cov.corners = static_cast<long>(r.FiniteNumber(r.Key(c, at, "corners"), at + "/corners"));
    cov.regions = r.Int(r.Key(c, at, "regions"), at + "/regions");
    cov.regions_covered = r.Int(r.Key(c, at, "regions_covered"), at + "/regions_covered");
    cov.covered_fraction = r.Number(r.Key(c, at, "covered_fraction"), at + "/covered_fraction");
    const json& border = r.Key(c, at, "border_share");
    static const char* sides[4] = {"left", "right", "top", "bottom"};
    for (int b = 0; b < 4; ++b)
      cov.border_share[b] = r.Number(r.Key(border, at + "/border_share", sides[b]), at + "/border_share/" + sides[b]);
    auto histogram = [&](const char* key, Histogram* h) {
      const std::string h_at = at + "/" + key;
      const json& o = r.Key(c, at, key);
      h->lo = r.FiniteNumber(r.Key(o, h_at, "lo"), h_at + "/lo");
      h->step = r.FiniteNumber(r.Key(o, h_at, "step"), h_at + "/step");
      h->counts = counts(o, h_at, "counts");
    };
    histogram("distance_m", &cov.distance_histogram);
    histogram("view_angle_deg", &cov.angle_histogram);
    const std::string h_at = at + "/heat_map";
    const json& heat = r.Key(c, at, "heat_map");
    cov.heat_cell_px = r.Int(r.Key(heat, h_at, "cell_px"), h_at + "/cell_px");
    cov.heat_cols = r.Int(r.Key(heat, h_at, "cols"), h_at + "/cols");
    cov.heat_rows = r.Int(r.Key(heat, h_at, "rows"), h_at + "/rows");
    if (cov.heat_cell_px < 1 || cov.heat_cols < 0 || cov.heat_rows < 0)
      r.Fail(h_at, "cell_px must be positive, cols and rows not negative");
    // No image is wider or taller than 2^24 px (ReadImage refuses more than 2^27 pixels).
    if (static_cast<double>(cov.heat_cell_px) * std::max(cov.heat_cols, cov.heat_rows) > (1 << 24))
      r.Fail(h_at, "cell_px x cols or rows is larger than any image");
    cov.heat = counts(heat, h_at, "corners");
    if (static_cast<double>(cov.heat_cols) * cov.heat_rows != static_cast<double>(cov.heat.size()))
      r.Fail(h_at + "/corners", "expected cols x rows = " + std::to_string(static_cast<long long>(cov.heat_cols) * cov.heat_rows) +
                                    " counts, got " + std::to_string(cov.heat.size()));
    cov.hints = r.Strings(r.Key(c, at, "hints"), at + "/hints");
    f.cameras.push_back(std::move(cov));
  }
  return f;
}

}  // namespace vical

#include "core/pipeline/fleet.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "core/diagnostics/statistics.h"
#include "core/geometry/so3.h"
#include "core/pipeline/json_reader.h"
#include "core/pipeline/plots_json.h"
#include "core/pipeline/report_html.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace vical {
namespace fs = std::filesystem;
using json = nlohmann::json;

void FleetOptions::Check() const {
  if (!(flag_sigmas > 0)) VICAL_THROW("fleet: flag_sigmas must be positive");
}

namespace {

// One estimated parameter of one rig: a vector with its sigmas, or a rotation (quaternion x, y, z,
// w with 3 tangent sigmas).
struct Value {
  std::vector<double> x, sigma;
  bool rotation = false;
  std::string unit;
};

struct Rig {
  std::string name, path, status, error;
  json results;  // without its run-dependent fields
  std::vector<std::string> causes;
  std::map<std::string, Value> parameters;
  std::vector<std::pair<std::string, std::string>> flags;  // parameter, reason
};

// results.json without what differs from run to run of the same data: timings, memory, wall times.
json Deterministic(json results) {
  if (!results.is_object()) return results;
  results.erase("timing_s");
  results.erase("peak_rss_mib");
  if (results.contains("solver") && results["solver"].is_object()) {
    json& s = results["solver"];
    for (auto it = s.begin(); it != s.end();) {
      const std::string k = it.key();
      it = k.size() > 2 && k.compare(k.size() - 2, 2, "_s") == 0 ? s.erase(it) : std::next(it);
    }
  }
  return results;
}

Eigen::Matrix3d RotationOf(const std::vector<double>& q) {
  return Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
}

}  // namespace

FleetSummary MergeFleet(const std::string& dir_name, const FleetOptions& options) {
  options.Check();
  const fs::path dir(dir_name);
  if (!fs::is_directory(dir)) VICAL_THROW(dir_name << ": not a folder");
  std::vector<Rig> rigs;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!e.is_directory() || name.empty() || name[0] == '.' || !fs::exists(e.path() / "status.json")) continue;
    Rig r;
    const std::string status_path = (e.path() / "status.json").string();
    const json status = ParseJsonFile(status_path, "a batch dataset's status.json");
    const JsonReader sr{status_path};
    r.name = sr.String(sr.Key(status, "", "name"), "/name");
    r.path = sr.String(sr.Key(status, "", "path"), "/path");
    r.status = sr.String(sr.Key(status, "", "status"), "/status");
    r.error = sr.String(sr.Key(status, "", "error"), "/error");
    if (r.status == "ok") {
      // calibrate: results.json; discover: final/results.json with the causes of discovery.json;
      // compare: the results of the model with the lowest BIC (comparison.json).
      fs::path results = e.path() / "results.json";
      if (!fs::exists(results)) results = e.path() / "final" / "results.json";
      if (!fs::exists(results) && fs::exists(e.path() / "comparison.json")) {
        const std::string cp = (e.path() / "comparison.json").string();
        const json c = ParseJsonFile(cp, "comparison.json");
        const JsonReader cr{cp};
        const json& models = cr.Array(c, "", "models");
        double best = INFINITY;
        for (size_t k = 0; k < models.size(); ++k) {
          const std::string at = "/models/" + std::to_string(k);
          const double bic = cr.Number(cr.Key(models[k], at, "bic"), at + "/bic");
          if (bic < best) best = bic, results = e.path() / cr.String(cr.Key(models[k], at, "imu_model"), at + "/imu_model") / "results.json";
        }
      }
      if (fs::exists(results)) {
        const std::string rp = results.string();
        r.results = Deterministic(ParseJsonFile(rp, "results.json"));
        const JsonReader rr{rp};
        const json& params = rr.Array(r.results, "", "parameters");
        for (size_t i = 0; i < params.size(); ++i) {
          const std::string at = "/parameters/" + std::to_string(i);
          Value v;
          const Eigen::VectorXd x = rr.Vector(rr.Key(params[i], at, "value"), at + "/value");
          const Eigen::VectorXd s = rr.Vector(rr.Key(params[i], at, "sigma"), at + "/sigma");
          v.x.assign(x.data(), x.data() + x.size());
          v.sigma.assign(s.data(), s.data() + s.size());
          v.rotation = v.x.size() == 4 && v.sigma.size() == 3;
          if (!v.rotation && v.x.size() != v.sigma.size()) rr.Fail(at, "value and sigma differ in length");
          if (params[i].contains("unit") && params[i]["unit"].is_string()) v.unit = params[i]["unit"].get<std::string>();
          r.parameters[rr.String(rr.Key(params[i], at, "name"), at + "/name")] = v;
        }
      }
      if (fs::exists(e.path() / "discovery.json")) {
        const std::string dp = (e.path() / "discovery.json").string();
        const json d = ParseJsonFile(dp, "discovery.json");
        const JsonReader dr{dp};
        r.causes = dr.Strings(dr.Key(d, "", "causes"), "/causes");
      }
    }
    rigs.push_back(std::move(r));
  }
  if (rigs.empty()) VICAL_THROW(dir_name << ": no dataset folders of a batch here (<name>/status.json)");
  std::sort(rigs.begin(), rigs.end(), [](const Rig& a, const Rig& b) { return a.name < b.name; });

  // The fleet's median and spread per parameter component; rotations about their median.
  // Every rig parameter; not gravity in the target frame, which says how the target stood in that
  // recording, not what the rig is.
  std::set<std::string> names;
  for (const Rig& r : rigs)
    for (const auto& [n, v] : r.parameters)
      if (n != "gravity_target") names.insert(n);
  json fleet = json::object();
  std::map<std::string, std::map<std::string, std::vector<double>>> deviation;  // parameter -> rig -> per component
  std::map<std::string, std::map<std::string, std::vector<double>>> zscore;     // the same in combined sigmas
  for (const std::string& n : names) {
    std::vector<Rig*> with;  // the rigs that estimated it (flagged below)
    for (Rig& r : rigs)
      if (r.parameters.count(n)) with.push_back(&r);
    const Value& first = with.front()->parameters.at(n);
    const size_t dim = first.rotation ? 3 : first.x.size();
    std::vector<std::vector<double>> comps(dim);  // per component, over the rigs
    std::vector<std::vector<double>> per_rig;     // each rig's components (rotation vectors for rotations)
    const Eigen::Matrix3d R_ref = first.rotation ? RotationOf(first.x) : Eigen::Matrix3d::Identity();
    for (const Rig* r : with) {
      const Value& v = r->parameters.at(n);
      std::vector<double> c;
      if (first.rotation) {
        const Eigen::Vector3d phi = LogSO3(RotationOf(v.x) * R_ref.transpose());
        c = {phi.x(), phi.y(), phi.z()};
      } else {
        c = v.x;
      }
      c.resize(dim, NAN);
      for (size_t i = 0; i < dim; ++i) comps[i].push_back(c[i]);
      per_rig.push_back(c);
    }
    std::vector<double> median(dim), spread(dim);
    for (size_t i = 0; i < dim; ++i) median[i] = Median(comps[i]);
    Eigen::Matrix3d R_med = R_ref;
    if (first.rotation) {
      R_med = ExpSO3<double>(Eigen::Vector3d(median[0], median[1], median[2])) * R_ref;
      for (size_t k = 0; k < with.size(); ++k) {  // rotation vectors about the median rotation
        const Eigen::Vector3d d = LogSO3(RotationOf(with[k]->parameters.at(n).x) * R_med.transpose());
        per_rig[k] = {d.x(), d.y(), d.z()};
      }
      std::fill(median.begin(), median.end(), 0.0);
    }
    for (size_t i = 0; i < dim; ++i) {
      std::vector<double> dev;
      for (const auto& c : per_rig) dev.push_back(std::abs(c[i] - median[i]));
      spread[i] = 1.4826 * Median(dev);
    }
    json entry;
    if (first.rotation) {
      const Eigen::Quaterniond q(R_med);
      entry["median"] = std::vector<double>{q.x(), q.y(), q.z(), q.w()};
    } else {
      entry["median"] = median;
    }
    entry["spread"] = spread;
    if (!first.unit.empty()) entry["unit"] = first.unit;
    fleet[n] = entry;
    for (size_t k = 0; k < with.size(); ++k) {
      Rig& r = *with[k];
      const Value& v = r.parameters.at(n);
      deviation[n][r.name] = per_rig[k];
      for (size_t i = 0; i < dim; ++i) {
        const double d = per_rig[k][i] - median[i];
        const double s = i < v.sigma.size() ? v.sigma[i] : NAN;
        const double scale = std::sqrt(spread[i] * spread[i] + s * s);
        const double z = std::abs(d) / scale;
        zscore[n][r.name].resize(dim, NAN);
        zscore[n][r.name][i] = d / scale;
        if (!(z > options.flag_sigmas)) continue;
        char reason[400];
        std::snprintf(reason, sizeof reason,
                      "%s[%zu] %s %+.4g%s from the fleet's median (spread %.3g, its sigma %.3g): %.1f times what "
                      "both explain",
                      n.c_str(), i, first.rotation ? "is rotated" : "lies", d, first.rotation ? " rad" : "", spread[i], s, z);
        r.flags.push_back({n + "[" + std::to_string(i) + "]", reason});
      }
    }
  }
  // Causes most of the fleet shares.
  std::map<std::string, int> cause_count;
  int ran = 0;
  for (const Rig& r : rigs) {
    if (r.status != "ok") continue;
    ++ran;
    for (const auto& c : std::set<std::string>(r.causes.begin(), r.causes.end())) ++cause_count[c];
  }
  std::vector<std::string> shared;
  for (const auto& [c, count] : cause_count)
    if (2 * count > ran) shared.push_back(c);

  json out;
  out["rigs"] = json::array();
  FleetSummary summary;
  summary.rigs = static_cast<int>(rigs.size());
  std::string text;
  for (const Rig& r : rigs) {
    json j;
    j["name"] = r.name;
    j["path"] = r.path;
    j["status"] = r.status;
    j["error"] = r.error;
    j["results"] = r.results.is_null() ? json::object() : r.results;
    j["causes"] = r.causes;
    j["flags"] = json::array();
    for (const auto& [p, reason] : r.flags) j["flags"].push_back({{"parameter", p}, {"reason", reason}});
    out["rigs"].push_back(j);
    summary.ok += r.status == "ok" ? 1 : 0;
    summary.failed += r.status == "ok" ? 0 : 1;
    summary.flagged += r.flags.empty() ? 0 : 1;
    text += "  " + r.name + ": " + r.status;
    if (!r.error.empty()) text += " (" + r.error + ")";
    for (const auto& [p, reason] : r.flags) text += "\n    flagged: " + reason;
    if (!r.causes.empty()) {
      text += "\n    causes:";
      for (const auto& c : r.causes) text += " " + c;
    }
    text += "\n";
  }
  out["fleet"] = fleet;
  out["shared_causes"] = shared;
  WriteFileAtomically((dir / "fleet.json").string(), out.dump(2) + "\n");

  // fleet.csv: a row per rig; rotations as rotation vectors about the fleet's median [rad].
  // The residuals' RMS per sensor (results.json "residuals"), after the parameters.
  static const char* kResiduals[3] = {"reprojection_px_rms", "gyro_rad_s_rms", "accel_m_s2_rms"};
  std::string csv = "name,status,flags";
  for (const std::string& n : names) {
    const size_t dim = fleet[n]["spread"].size();
    for (size_t i = 0; i < dim; ++i) csv += "," + n + "[" + std::to_string(i) + "]," + n + "[" + std::to_string(i) + "]_sigma";
  }
  for (const char* k : kResiduals) csv += std::string(",") + k;
  csv += "\n";
  for (const Rig& r : rigs) {
    std::string flags;
    for (const auto& [p, reason] : r.flags) flags += (flags.empty() ? "" : " ") + p;
    csv += r.name + "," + r.status + "," + flags;
    for (const std::string& n : names) {
      const size_t dim = fleet[n]["spread"].size();
      const auto d = deviation[n].find(r.name);
      for (size_t i = 0; i < dim; ++i) {
        char b[64];
        if (d == deviation[n].end()) {
          csv += ",,";
          continue;
        }
        const Value& v = r.parameters.at(n);
        std::snprintf(b, sizeof b, ",%.10g,%.6g", v.rotation ? d->second[i] : v.x[i], i < v.sigma.size() ? v.sigma[i] : NAN);
        csv += b;
      }
    }
    for (const char* k : kResiduals) {
      csv += ",";
      if (r.results.is_object() && r.results.contains("residuals") && r.results["residuals"].contains(k) &&
          r.results["residuals"][k].is_number()) {
        char b[32];
        std::snprintf(b, sizeof b, "%.6g", r.results["residuals"][k].get<double>());
        csv += b;
      }
    }
    csv += "\n";
  }
  WriteFileAtomically((dir / "fleet.csv").string(), csv);
  // Per parameter, each rig's deviation from the fleet's median in the sigmas that flag it.
  PlotSection section;
  section.title = "Rigs against the fleet";
  section.text = "Each rig's deviation from the fleet's median per parameter component, in units of "
                 "sqrt(spread^2 + sigma^2); beyond the dashed lines a rig is flagged.";
  std::map<std::string, int> index;
  for (size_t k = 0; k < rigs.size(); ++k) index[rigs[k].name] = static_cast<int>(k);
  static const char* colours[3] = {"#1f77b4", "#d62728", "#2ca02c"};
  for (const std::string& n : names) {
    Plot plot;
    plot.name = "fleet-" + n;
    for (char& c : plot.name)
      if (!std::isalnum(static_cast<unsigned char>(c))) c = '-';
    plot.options.title = n;
    plot.options.x_label = "rig (in name order, as in the table)";
    plot.options.y_label = "deviation / sqrt(spread^2 + sigma^2)";
    plot.options.symmetric_y = true;
    plot.options.height = 240;
    const size_t dim = fleet[n]["spread"].size();
    for (size_t i = 0; i < dim && i < 3; ++i) {
      PlotSeries pts;
      pts.label = n + "[" + std::to_string(i) + "]";
      pts.style = SeriesStyle::kPoints;
      pts.color = colours[i];
      for (const auto& [rig, z] : zscore[n])
        if (i < z.size()) pts.x.push_back(index[rig]), pts.y.push_back(z[i]);
      plot.series.push_back(pts);
    }
    for (double y : {options.flag_sigmas, -options.flag_sigmas}) {
      PlotSeries line;
      line.label = y > 0 ? "flag threshold" : "";
      line.x = {-0.5, rigs.size() - 0.5};
      line.y = {y, y};
      line.color = "#7f7f7f";
      line.dashed = true;
      plot.series.push_back(line);
    }
    plot.caption = "Points: the rigs' components of " + n + " off the fleet's median, in combined sigmas; dashed: "
                   "the flag threshold.";
    section.plots.push_back(std::move(plot));
  }
  WritePlotsJson({section}, (dir / "plots.json").string());
  WriteHtmlReport(dir.string());  // the fleet page
  char head[200];
  std::snprintf(head, sizeof head, "fleet of %d rigs: %d ran, %d failed, %d flagged\n", summary.rigs, summary.ok,
                summary.failed, summary.flagged);
  summary.text = head + text;
  if (!shared.empty()) {
    summary.text += "causes most of the fleet shares (the product's, not a rig's):";
    for (const auto& c : shared) summary.text += " " + c;
    summary.text += "\n";
  }
  return summary;
}

}  // namespace vical

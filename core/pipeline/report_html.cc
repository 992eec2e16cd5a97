#include "core/pipeline/report_html.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>

#include "core/pipeline/json_reader.h"
#include "core/pipeline/plots_json.h"
#include "core/pipeline/results_reader.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace vical {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

std::string Anchor(const std::string& s) {
  std::string o;
  for (char c : s) o += std::isalnum(static_cast<unsigned char>(c)) ? static_cast<char>(std::tolower(c)) : '-';
  return o;
}

const char* kStyle = R"css(
body{font-family:sans-serif;margin:0 auto;max-width:1000px;padding:0 16px 40px;color:#222;line-height:1.4}
h1{font-size:1.6em;margin:.8em 0 .2em}h2{font-size:1.3em;border-bottom:1px solid #ccc;margin-top:1.6em}
h3{font-size:1.1em}
table{border-collapse:collapse;margin:.5em 0;font-size:.92em}
th,td{border:1px solid #ddd;padding:3px 8px;text-align:left;vertical-align:top}
th{background:#f4f4f4}td.n,th.n{text-align:right;font-variant-numeric:tabular-nums}
.verdict{padding:8px 12px;border-radius:4px;margin:1em 0;font-weight:bold}
.ok{background:#e6f4ea;border:1px solid #8ccf9c}.bad{background:#fdecea;border:1px solid #f1a39a}
.warn{background:#fff7e0;border:1px solid #f0d48a;padding:6px 12px}
figure{display:inline-block;vertical-align:top;margin:1.2em 12px 0 0;page-break-inside:avoid;break-inside:avoid}
figure svg{max-width:100%;height:auto;display:block}
figcaption{font-size:.88em;color:#444;max-width:900px}
nav ul{columns:2;font-size:.92em}
.muted{color:#666;font-size:.9em}
@media print{nav{display:none}body{max-width:none}h2{page-break-before:auto}a{color:inherit;text-decoration:none}}
)css";

// The HTML page under construction, with its table of contents.
class Page {
 public:
  explicit Page(std::string title) : title_(std::move(title)) {}
  std::ostringstream& body() { return body_; }
  void Section(const std::string& title) {
    const std::string id = Anchor(title) + "-" + std::to_string(toc_.size());
    toc_.push_back({id, title});
    body_ << "<h2 id=\"" << id << "\">" << XmlEscape(title) << "</h2>\n";
  }
  // An element id not used before on this page ("name", then "name-2", ...).
  std::string NextId(const std::string& name) {
    const int n = ++ids_[name];
    return n == 1 ? name : name + "-" + std::to_string(n);
  }
  std::string Finish(const std::string& subtitle, const std::string& generator) const {
    std::ostringstream o;
    o << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" << XmlEscape(title_)
      << "</title>\n<style>" << kStyle << "</style></head>\n<body>\n<h1>" << XmlEscape(title_) << "</h1>\n<p class=\"muted\">"
      << XmlEscape(subtitle) << "</p>\n<nav><ul>\n";
    for (const auto& [id, t] : toc_) o << "<li><a href=\"#" << id << "\">" << XmlEscape(t) << "</a></li>\n";
    o << "</ul></nav>\n" << body_.str()
      << "<p class=\"muted\">Plots are static SVG; each caption says what its curves and bands mean.</p>\n"
         "<p class=\"muted\" id=\"generator\">Written by "
      << XmlEscape(generator) << "</p>\n</body></html>\n";
    return o.str();
  }

 private:
  std::string title_;
  std::ostringstream body_;
  std::vector<std::pair<std::string, std::string>> toc_;
  std::map<std::string, int> ids_;
};

// A number from a JSON file as shown: `digits` significant digits, times `scale`; the span names
// the value's JSON pointer for checks.
std::string Num(double v, const std::string& pointer, int digits = 6, double scale = 1) {
  std::ostringstream o;
  o << "<span class=\"num\" data-json=\"" << XmlEscape(pointer) << "\"";
  if (scale != 1) {
    char s[32];
    std::snprintf(s, sizeof s, "%.17g", scale);
    o << " data-scale=\"" << s << "\"";
  }
  o << ">";
  if (std::isfinite(v)) {
    char b[40];
    std::snprintf(b, sizeof b, "%.*g", digits, v * scale);
    o << b;
  } else {
    o << "n/a";
  }
  o << "</span>";
  return o.str();
}

// The value at `pointer` of `doc` as a number (null: NaN); throws naming file and pointer.
double At(const JsonReader& r, const json& doc, const std::string& pointer) {
  const json::json_pointer p(pointer);
  if (!doc.contains(p)) r.Fail(pointer, "missing");
  return r.Number(doc.at(p), pointer);
}

void Figures(Page& page, const std::vector<PlotSection>& sections, const std::string& prefix = "") {
  for (const PlotSection& s : sections) {
    page.Section(prefix + s.title);
    if (!s.text.empty()) page.body() << "<p>" << XmlEscape(s.text) << "</p>\n";
    for (const Plot& p : s.plots) {
      const std::string id = page.NextId(Anchor(prefix) + p.name);
      page.body() << "<figure class=\"plot-figure\" id=\"" << XmlEscape(id) << "\" style=\"max-width:" << p.options.width
                  << "px\">\n" << RenderSvg(p, id) << "<figcaption>" << XmlEscape(p.caption) << "</figcaption></figure>\n";
    }
  }
}

// One of the folder's JSON files, parsed, with its reader (errors name the file).
struct JsonFile {
  std::string path;
  json doc;
  JsonReader reader{path};
  JsonFile(const fs::path& dir, const char* name) : path((dir / name).string()), doc(ParseJsonFile(path, name)) {}
  JsonFile(const JsonFile&) = delete;
  JsonFile& operator=(const JsonFile&) = delete;
};

std::vector<PlotSection> PlotsIn(const fs::path& dir) {
  const fs::path p = dir / "plots.json";
  return fs::exists(p) ? ReadPlotsJson(p.string()) : std::vector<PlotSection>{};
}

// --- calibration (calibrate, ingest, a compare model, discovery's final model) --------------------

// Three numbers as Num shows them, value(i) at JSON pointer pointer(i), separated by spaces.
template <typename Value, typename Pointer>
std::string Triple(const Value& value, const Pointer& pointer, int digits, double scale) {
  std::string out;
  for (int i = 0; i < 3; ++i) {
    if (i) out += ' ';
    out += Num(value(i), pointer(i), digits, scale);
  }
  return out;
}
// A 3-vector at `pointer`/i, and a transform's translation (column 3 of its rows 0..2) at `pointer`/i/3.
std::string VectorCells(const Eigen::Vector3d& v, const std::string& pointer, int digits, double scale) {
  return Triple([&](int i) { return v[i]; }, [&](int i) { return pointer + "/" + std::to_string(i); }, digits, scale);
}
std::string TranslationCells(const Pose& T, const std::string& pointer) {
  return Triple([&](int i) { return T.t[i]; }, [&](int i) { return pointer + "/" + std::to_string(i) + "/3"; }, 6, 1e3);
}

// A rig's cameras (results.json "cameras"): each one's T_cam_imu translation and time offset with
// sigmas, and T_cn_cnm1 from the previous camera with its sigmas.
void RigCamerasTable(Page& page, const std::vector<RigCameraResult>& cameras, const std::string& prefix) {
  auto& b = page.body();
  page.Section(prefix + "Rig cameras");
  b << "<p>Every camera of the joint estimate (one trajectory, one IMU). T_cn_cnm1 maps the previous camera's "
       "coordinates to this camera's (Kalibr's camchain); its sigmas come from the joint covariance of both cameras' "
       "T_cam_imu. A camera whose clock is another's shares that camera's time offset.</p>\n"
       "<table class=\"rig\"><tr><th>camera</th><th>clock</th><th class=\"n\">T_cam_imu translation [mm]</th>"
       "<th class=\"n\">sigma [mm]</th><th class=\"n\">time offset [ms]</th><th class=\"n\">T_cn_cnm1 translation [mm]</th>"
       "<th class=\"n\">sigma [mm]</th><th class=\"n\">sigma rotation [deg]</th><th class=\"n\">corner RMS [px]</th>"
       "<th class=\"n\">frames used</th></tr>\n";
  for (const RigCameraResult& c : cameras) {
    const std::string at = "/cameras/" + c.name;
    b << "<tr><td>" << XmlEscape(c.name) << "</td><td>" << XmlEscape(c.clock) << "</td><td class=\"n\">"
      << TranslationCells(c.T_cam_imu, at + "/T_cam_imu") << "</td>";
    b << "<td class=\"n\">" << VectorCells(c.sigma_translation_m, at + "/sigma/T_cam_imu_translation_m", 3, 1e3) << "</td><td class=\"n\">"
      << Num(c.timeshift_cam_imu_s, at + "/timeshift_cam_imu", 6, 1e3) << " &plusmn; "
      << Num(c.sigma_timeshift_s, at + "/sigma/timeshift_cam_imu_s", 3, 1e3) << "</td>";
    if (c.has_T_cn_cnm1) {
      b << "<td class=\"n\">" << TranslationCells(c.T_cn_cnm1, at + "/T_cn_cnm1") << " (from " << XmlEscape(c.previous) << ")</td><td class=\"n\">"
        << VectorCells(c.sigma_T_cn_cnm1_translation_m, at + "/sigma/T_cn_cnm1_translation_m", 3, 1e3) << "</td><td class=\"n\">"
        << VectorCells(c.sigma_T_cn_cnm1_rotation_rad, at + "/sigma/T_cn_cnm1_rotation_rad", 3, 180 / M_PI) << "</td>";
    } else {
      b << "<td>reference</td><td></td><td></td>";
    }
    b << "<td class=\"n\">" << Num(c.reprojection.rms, at + "/reprojection_px_rms", 4) << "</td><td class=\"n\">"
      << c.frames_used << " of " << c.frames_total << "</td></tr>\n";
  }
  b << "</table>\n";
}

// A rig's further IMUs (results.json "imus"): each one's mount T_i_b and clock with sigmas, its model
// and residuals.
void RigImusTable(Page& page, const std::vector<RigImuResult>& imus, const std::string& prefix) {
  auto& b = page.body();
  page.Section(prefix + "Rig IMUs");
  b << "<p>Every IMU beside the reference (whose frame the trajectory is): T_i_b maps the reference IMU's coordinates to "
       "this IMU's (Kalibr's imu chain), its clock reads t_reference = t_i + time offset. Its intrinsics are in the "
       "parameter table under its name.</p>\n<table class=\"rig\"><tr><th>IMU</th><th>model</th>"
       "<th class=\"n\">T_i_b translation [mm]</th><th class=\"n\">sigma [mm]</th><th class=\"n\">sigma rotation [deg]</th>"
       "<th class=\"n\">time offset [ms]</th><th class=\"n\">gyro RMS [rad/s]</th><th class=\"n\">accel RMS [m/s^2]</th>"
       "<th class=\"n\">samples used</th></tr>\n";
  for (const RigImuResult& m : imus) {
    const std::string at = "/imus/" + m.name;
    b << "<tr><td>" << XmlEscape(m.name) << "</td><td>" << XmlEscape(m.imu_model) << "</td><td class=\"n\">"
      << TranslationCells(m.T_i_b, at + "/T_i_b") << "</td><td class=\"n\">"
      << VectorCells(m.sigma_translation_m, at + "/sigma/T_i_b_translation_m", 3, 1e3) << "</td><td class=\"n\">"
      << VectorCells(m.sigma_rotation_rad, at + "/sigma/T_i_b_rotation_rad", 3, 180 / M_PI)
      << "</td><td class=\"n\">" << Num(m.time_offset_s, at + "/time_offset", 6, 1e3) << " &plusmn; "
      << Num(m.sigma_time_offset_s, at + "/sigma/time_offset_s", 3, 1e3) << "</td><td class=\"n\">"
      << Num(m.gyroscope.rms, at + "/gyro_rad_s_rms", 4) << "</td><td class=\"n\">"
      << Num(m.accelerometer.rms, at + "/accel_m_s2_rms", 4) << "</td><td class=\"n\">" << m.samples_used << " of "
      << m.samples_total << "</td></tr>\n";
  }
  b << "</table>\n";
}

// `prefix` goes before every heading (a model's name in a comparison).
// RFC 4648 base64, for images inlined as data: URLs (the report fetches nothing).
std::string Base64(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const uint32_t a = static_cast<uint8_t>(bytes[i]);
    const uint32_t b = i + 1 < bytes.size() ? static_cast<uint8_t>(bytes[i + 1]) : 0;
    const uint32_t c = i + 2 < bytes.size() ? static_cast<uint8_t>(bytes[i + 2]) : 0;
    const uint32_t n = (a << 16) | (b << 8) | c;
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[n & 63] : '=';
  }
  return out;
}

// results.json "camera_error_findings": per camera its figures (PNG files beside results.json,
// inlined) and its outlying pixels.
void CameraErrorFindingsSection(Page& page, const fs::path& dir, const json& doc, const std::string& prefix) {
  auto& b = page.body();
  page.Section(prefix + "Camera error: frames and outlying pixels");
  for (const auto& [camera, c] : doc["camera_error_findings"].items()) {
    if (!c.is_object()) continue;
    b << "<h3>" << XmlEscape(camera) << "</h3>\n";
    if (c.contains("figures") && c["figures"].is_array())
      for (const json& fig : c["figures"]) {
        const std::string file = fig.value("file", "");
        std::ifstream in(dir / file, std::ios::binary);
        const std::string png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        b << "<figure>";
        if (png.empty()) b << "<p class=\"warn\">" << XmlEscape(file) << " is missing</p>";
        else b << "<img alt=\"" << XmlEscape(file) << "\" src=\"data:image/png;base64," << Base64(png) << "\">";
        b << "<figcaption>" << XmlEscape(fig.value("caption", "")) << "</figcaption></figure>\n";
      }
    const json& pixels = c.value("outlying_pixels", json::array());
    b << "<p>Outlying pixels (" << XmlEscape(c.value("outlying_rule", "")) << "): " << pixels.size() << (pixels.empty() ? "." : ":")
      << "</p>\n";
    if (!pixels.empty()) {
      b << "<table class=\"outlying\"><tr><th class=\"n\">u</th><th class=\"n\">v</th><th class=\"n\">frames using it</th>"
           "<th class=\"n\">outlying in</th><th class=\"n\">mean residual [levels]</th></tr>\n";
      for (size_t i = 0; i < pixels.size() && i < 50; ++i) {
        const std::string at = "/camera_error_findings/" + camera + "/outlying_pixels/" + std::to_string(i) + "/";
        b << "<tr>";
        for (const char* key : {"u", "v", "frames_used", "frames_outlying"})
          b << "<td class=\"n\">" << Num(pixels[i].value(key, 0.0), at + key, 10) << "</td>";
        b << "<td class=\"n\">" << Num(pixels[i].value("mean_residual", 0.0), at + "mean_residual", 3) << "</td></tr>\n";
      }
      b << "</table>\n";
      if (pixels.size() > 50) b << "<p>The first 50 of " << pixels.size() << "; all are in results.json.</p>\n";
    }
  }
}

void CalibrationBody(Page& page, const fs::path& dir, const std::string& source, bool with_plots,
                     const std::string& prefix = "") {
  const JsonFile file(dir, "results.json");
  const ResultsFile f = ReadResultsJson(file.path);  // checks the format, names file and key
  const json& doc = file.doc;
  const JsonReader& r = file.reader;
  auto& b = page.body();
  b << "<div data-source=\"" << XmlEscape(source) << "\">\n";
  if (f.valid)
    b << "<div class=\"verdict ok\">Valid calibration of " << XmlEscape(f.dataset) << "</div>\n";
  else {
    b << "<div class=\"verdict bad\">Not a valid calibration of " << XmlEscape(f.dataset) << "<ul>";
    for (const auto& why : f.invalid_reasons) b << "<li>" << XmlEscape(why) << "</li>";
    b << "</ul></div>\n";
  }
  if (!f.has_calibration) {
    b << "</div>\n";
    return;
  }
  page.Section(prefix + "Summary");
  b << "<p>IMU model <b>" << XmlEscape(f.imu_model) << "</b>, camera error <b>" << XmlEscape(f.camera_error)
    << "</b>, camera <b>" << XmlEscape(f.camera) << "</b>; estimated effects: "
    << XmlEscape(f.effects.empty() ? std::string("none") : [&] {
         std::string e;
         for (const auto& x : f.effects) e += (e.empty() ? "" : ", ") + x;
         return e;
       }()) << ".</p>\n";
  b << "<table class=\"summary\"><tr><th>quantity</th><th class=\"n\">x</th><th class=\"n\">y</th><th class=\"n\">z</th>"
       "<th>unit</th></tr>\n";
  b << "<tr><td>T_cam_imu translation</td>";
  for (int i = 0; i < 3; ++i) b << "<td class=\"n\">" << Num(f.T_cam_imu(i, 3), "/T_cam_imu/" + std::to_string(i) + "/3", 6, 1e3) << "</td>";
  b << "<td>mm</td></tr>\n<tr><td>sigma translation</td>";
  for (int i = 0; i < 3; ++i)
    b << "<td class=\"n\">" << Num(f.sigma_translation_m[i], "/sigma/T_cam_imu_translation_m/" + std::to_string(i), 3, 1e3) << "</td>";
  b << "<td>mm</td></tr>\n<tr><td>sigma rotation</td>";
  for (int i = 0; i < 3; ++i)
    b << "<td class=\"n\">" << Num(f.sigma_rotation_rad[i], "/sigma/T_cam_imu_rotation_rad/" + std::to_string(i), 3, 180 / M_PI)
      << "</td>";
  b << "<td>deg</td></tr>\n<tr><td>timeshift_cam_imu (t_imu = t_cam + shift)</td><td class=\"n\" colspan=\"3\">"
    << Num(f.timeshift_cam_imu_s, "/timeshift_cam_imu", 6, 1e3) << " &plusmn; " << Num(f.sigma_timeshift_s, "/sigma/timeshift_cam_imu_s", 3, 1e3)
    << "</td><td>ms</td></tr>\n<tr><td>gravity in the target frame</td>";
  for (int i = 0; i < 3; ++i) b << "<td class=\"n\">" << Num(f.gravity_target[i], "/gravity_target/" + std::to_string(i), 6) << "</td>";
  b << "<td>m/s^2</td></tr></table>\n";
  b << "<h3>T_cam_imu (maps IMU coordinates to camera coordinates)</h3><table class=\"matrix\">";
  for (int i = 0; i < 4; ++i) {
    b << "<tr>";
    for (int j = 0; j < 4; ++j) b << "<td class=\"n\">" << Num(f.T_cam_imu(i, j), "/T_cam_imu/" + std::to_string(i) + "/" + std::to_string(j), 8) << "</td>";
    b << "</tr>";
  }
  b << "</table>\n";
  if (!f.cameras.empty()) RigCamerasTable(page, f.cameras, prefix);
  if (!f.imus.empty()) RigImusTable(page, f.imus, prefix);

  page.Section(prefix + "Estimated parameters");
  b << "<p>Every estimated parameter with its 1-sigma uncertainty from the covariance (rotations: sigma per "
       "tangent coordinate in radians; quaternions as x, y, z, w).</p>\n<table class=\"parameters\"><tr><th>parameter</th>"
       "<th>value</th><th>sigma</th><th>unit</th></tr>\n";
  for (size_t i = 0; i < f.parameters.size(); ++i) {
    const ParameterEstimate& p = f.parameters[i];
    const std::string at = "/parameters/" + std::to_string(i);
    b << "<tr><td>" << XmlEscape(p.name) << "</td><td class=\"n\">";
    for (int k = 0; k < p.value.size(); ++k) b << (k ? " " : "") << Num(p.value[k], at + "/value/" + std::to_string(k), 6);
    b << "</td><td class=\"n\">";
    for (int k = 0; k < p.sigma.size(); ++k) b << (k ? " " : "") << Num(p.sigma[k], at + "/sigma/" + std::to_string(k), 3);
    b << "</td><td>" << XmlEscape(p.unit) << "</td></tr>\n";
  }
  b << "</table>\n";

  page.Section(prefix + "Residuals and noise");
  b << "<table class=\"residuals\"><tr><th>sensor</th><th class=\"n\">RMS</th><th class=\"n\">mean |e|</th>"
       "<th class=\"n\">normalised RMS</th><th>unit</th></tr>\n";
  const struct {
    const char *name, *key, *unit;
  } sensors[] = {{"reprojection", "reprojection", "px"}, {"gyroscope", "gyro", "rad/s"}, {"accelerometer", "accel", "m/s^2"}};
  if (doc.contains("residuals") && doc["residuals"].contains("direct_levels_rms")) {
    const std::string at = "/residuals/direct_levels_";
    b << "<tr><td>direct (grey levels)</td><td class=\"n\">" << Num(At(r, doc, at + "rms"), at + "rms", 4)
      << "</td><td class=\"n\">" << Num(At(r, doc, at + "mean"), at + "mean", 4) << "</td><td class=\"n\">"
      << Num(At(r, doc, "/residuals/direct_normalized_rms"), "/residuals/direct_normalized_rms", 4) << "</td><td>levels</td></tr>\n";
  }
  for (const auto& s : sensors) {
    const std::string unit_key = std::string(s.key) == "reprojection" ? "px" : std::string(s.key) == "gyro" ? "rad_s" : "m_s2";
    const std::string rms = "/residuals/" + std::string(s.key) + "_" + unit_key + "_rms";
    const std::string mean = "/residuals/" + std::string(s.key) + "_" + unit_key + "_mean";
    const std::string norm = "/residuals/" + std::string(s.key) + "_normalized_rms";
    b << "<tr><td>" << s.name << "</td><td class=\"n\">" << Num(At(r, doc, rms), rms, 4) << "</td><td class=\"n\">"
      << Num(At(r, doc, mean), mean, 4) << "</td><td class=\"n\">" << Num(At(r, doc, norm), norm, 4) << "</td><td>"
      << s.unit << "</td></tr>\n";
  }
  b << "</table>\n<p>Normalised RMS: the RMS of the residuals divided by the noise model's sigma (1 where the "
       "noise model fits).</p>\n";
  if (doc.contains("noise_levels") && doc["noise_levels"].is_object()) {
    const json& nl = doc["noise_levels"];
    b << "<p>Noise levels estimated from the data (variance components)"
      << (nl.value("used_for_sigmas", false) ? ", used for the sigmas above" : ", not used for the sigmas")
      << ":</p>\n<table class=\"noise\"><tr><th>sensor</th><th class=\"n\">assumed</th><th class=\"n\">estimated</th>"
         "<th class=\"n\">ratio</th><th>unit</th></tr>\n";
    for (const auto& [kind, v] : nl.items()) {
      if (!v.is_object()) continue;
      const std::string at = "/noise_levels/" + kind;
      b << "<tr><td>" << XmlEscape(kind) << "</td><td class=\"n\">" << Num(At(r, doc, at + "/assumed"), at + "/assumed", 4)
        << "</td><td class=\"n\">" << Num(At(r, doc, at + "/estimated"), at + "/estimated", 4) << "</td><td class=\"n\">"
        << Num(At(r, doc, at + "/ratio"), at + "/ratio", 3) << "</td><td>" << XmlEscape(v.value("unit", "")) << "</td></tr>\n";
    }
    b << "</table>\n";
  }

  if (doc.contains("camera_error_findings") && doc["camera_error_findings"].is_object())
    CameraErrorFindingsSection(page, dir, doc, prefix);

  page.Section(prefix + "Warnings");
  if (f.warnings.empty()) b << "<p>None.</p>\n";
  else {
    b << "<ul class=\"warnings\">";
    for (const auto& w : f.warnings) b << "<li class=\"warn\">" << XmlEscape(w) << "</li>";
    b << "</ul>\n";
  }

  page.Section(prefix + "Data and solver");
  b << "<table class=\"data\"><tr><td>frames used / in the recording</td><td class=\"n\">"
    << Num(f.frames_used, "/data/frames_used", 10) << " / " << Num(f.frames_total, "/data/frames_total", 10)
    << "</td></tr><tr><td>IMU samples used</td><td class=\"n\">" << Num(f.imu_samples_used, "/data/imu_samples_used", 10)
    << "</td></tr><tr><td>solver iterations</td><td class=\"n\">" << Num(f.solver_iterations, "/solver/iterations", 10)
    << "</td></tr><tr><td>cost initial / final</td><td class=\"n\">" << Num(f.solver_initial_cost, "/solver/initial_cost", 7)
    << " / " << Num(f.solver_final_cost, "/solver/final_cost", 7) << "</td></tr><tr><td>converged</td><td>"
    << (f.solver_converged ? "yes" : "no") << "</td></tr><tr><td>solver wall time [s]</td><td class=\"n\">"
    << Num(f.solver_wall_s, "/solver/wall_s", 3) << "</td></tr></table>\n";
  if (doc.contains("data") && doc["data"].contains("exclusions") && doc["data"]["exclusions"].is_array()) {
    b << "<h3>Left out of the calibration (screening)</h3><table class=\"exclusions\"><tr><th>kind</th><th>what</th></tr>\n";
    for (const json& x : doc["data"]["exclusions"])
      b << "<tr><td>" << XmlEscape(x.value("kind", "")) << "</td><td>" << XmlEscape(x.value("message", "")) << "</td></tr>\n";
    b << "</table>\n";
  }
  if (doc.contains("data") && doc["data"].contains("channels") && doc["data"]["channels"].is_array()) {
    const json& ch = doc["data"]["channels"];
    b << "<h3>Message channels (live ingest, LCM log)</h3><table class=\"channels\"><tr><th>channel</th>"
         "<th class=\"n\">received</th><th class=\"n\">accepted</th><th class=\"n\">malformed</th>"
         "<th class=\"n\">duplicates</th><th class=\"n\">out of order</th><th class=\"n\">lost</th>"
         "<th class=\"n\">gaps</th><th class=\"n\">largest gap [s]</th><th class=\"n\">rate [Hz]</th></tr>\n";
    for (size_t i = 0; i < ch.size(); ++i) {
      const std::string at = "/data/channels/" + std::to_string(i);
      b << "<tr><td>" << XmlEscape(ch[i].value("channel", "")) << "</td>";
      for (const char* key : {"/received", "/accepted", "/malformed", "/duplicates", "/out_of_order", "/lost", "/gaps"})
        b << "<td class=\"n\">" << Num(At(r, doc, at + key), at + key, 10) << "</td>";
      b << "<td class=\"n\">" << Num(At(r, doc, at + "/largest_gap_s"), at + "/largest_gap_s", 3) << "</td><td class=\"n\">"
        << Num(At(r, doc, at + "/rate_hz"), at + "/rate_hz", 4) << "</td></tr>\n";
    }
    b << "</table>\n";
  }
  b << "</div>\n";
  if (with_plots) Figures(page, PlotsIn(dir), prefix);
}

// --- compare -------------------------------------------------------------------------------------

// The plots of several fits drawn over each other: for each plot name the models share, the first
// series of each model (histograms, spectra: the first axis' or the residual's curve) in its colour.
std::vector<PlotSection> OverlaidPlots(const std::vector<std::pair<std::string, std::vector<PlotSection>>>& models) {
  static const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  const std::vector<std::string> overlaid = {"gyroscope-histogram", "accelerometer-histogram", "gyroscope-spectrum",
                                             "accelerometer-spectrum"};
  PlotSection section{"Models overlaid", "The same plots of every model's fit on one axis, one colour per model.", {}};
  for (const std::string& name : overlaid) {
    Plot out;
    bool reference_added = false;
    for (size_t m = 0; m < models.size(); ++m)
      for (const PlotSection& s : models[m].second)
        for (const Plot& p : s.plots) {
          if (p.name != name || p.series.empty()) continue;
          if (out.name.empty()) {
            out.name = "overlay-" + name;
            out.options = p.options;
            out.options.title = p.options.title + ", per model";
          }
          // Spectra: the mean power over the axes; histograms: the residuals' density.
          PlotSeries s0 = p.series.front();
          if (name.find("spectrum") != std::string::npos) {
            int axes = 0;
            std::vector<double> sum(s0.y.size(), 0.0);
            for (const PlotSeries& ps : p.series)
              if (!ps.dashed && ps.y.size() == sum.size()) {
                for (size_t i = 0; i < sum.size(); ++i) sum[i] += ps.y[i];
                ++axes;
              }
            for (size_t i = 0; i < sum.size(); ++i) s0.y[i] = sum[i] / std::max(1, axes);
          }
          s0.label = models[m].first;
          s0.color = colours[m % 6];
          out.series.push_back(s0);
          if (!reference_added) {  // the unit Gaussian / white level, drawn once
            for (const PlotSeries& ps : p.series)
              if (ps.color == "#000000") {
                PlotSeries ref = ps;
                ref.dashed = true;
                out.series.push_back(ref);
                reference_added = true;
                break;
              }
          }
        }
    if (out.series.empty()) continue;
    out.caption = name.find("spectrum") != std::string::npos
                      ? "Each model's whitened residual power per frequency band, averaged over the three axes; white "
                        "noise of unit variance is flat at 1 (dashed). A model that removes structure lowers the bands above 1."
                      : "Each model's density of whitened residuals against the unit Gaussian (dashed): the model "
                        "whose histogram follows it leaves noise only.";
    section.plots.push_back(std::move(out));
  }
  return section.plots.empty() ? std::vector<PlotSection>{} : std::vector<PlotSection>{section};
}

void CompareBody(Page& page, const fs::path& dir) {
  const JsonFile file(dir, "comparison.json");
  const json& doc = file.doc;
  const JsonReader& r = file.reader;
  const json& models = r.Array(doc, "", "models");
  auto& b = page.body();
  page.Section("Model comparison");
  b << "<div data-source=\"comparison.json\"><p>The same data calibrated with each IMU model, all of its effects "
       "estimated. Cost is half the sum of squared whitened residuals; k the estimated parameters (splines "
       "included); -2 ln L is 2 cost where the profile's noise levels weight every model, and 2 cost + sum_k n_k "
       "ln(sigma_k^2 / sigma_k0^2) where each model was weighted with the noise levels estimated from its own "
       "residuals (sigma_k0 the profile's; the levels then count in k); AIC = -2 ln L + 2 k, BIC = -2 ln L + k ln n. "
       "Lower is better; a BIC lower by more than 10 is strong evidence.</p>\n<table class=\"comparison\"><tr><th>model</th><th class=\"n\">final cost</th><th class=\"n\">k</th>"
       "<th class=\"n\">AIC</th><th class=\"n\">BIC</th><th class=\"n\">camera RMS [px or levels]</th>"
       "<th class=\"n\">gyro RMS [rad/s]</th><th class=\"n\">accel RMS [m/s^2]</th><th class=\"n\">sigma t [mm]</th>"
       "<th class=\"n\">sigma rot [deg]</th><th class=\"n\">sigma shift [ms]</th><th class=\"n\">BIC - lowest</th></tr>\n";
  std::vector<std::pair<std::string, std::vector<PlotSection>>> plots;
  double lowest_bic = INFINITY;
  for (size_t i = 0; i < models.size(); ++i) lowest_bic = std::min(lowest_bic, At(r, doc, "/models/" + std::to_string(i) + "/bic"));
  for (size_t i = 0; i < models.size(); ++i) {
    const std::string at = "/models/" + std::to_string(i);
    const std::string name = r.String(r.Key(models[i], at, "imu_model"), at + "/imu_model");
    b << "<tr><td><a href=\"#model-" << Anchor(name) << "\">" << XmlEscape(name) << "</a></td>";
    for (const auto& [key, digits] : std::vector<std::pair<std::string, int>>{{"/final_cost", 8}, {"/num_parameters", 6}, {"/aic", 8}, {"/bic", 8}})
      b << "<td class=\"n\">" << Num(At(r, doc, at + key), at + key, digits) << "</td>";
    // The camera error's residual: the corners' [px], or the direct error's [grey levels].
    const std::string direct_key = at + "/residual_rms/direct_levels";
    if (doc.contains(json::json_pointer(direct_key)))
      b << "<td class=\"n\">" << Num(At(r, doc, direct_key), direct_key, 4) << " levels</td>";
    else
      b << "<td class=\"n\">" << Num(At(r, doc, at + "/residual_rms/reprojection_px"), at + "/residual_rms/reprojection_px", 4)
        << " px</td>";
    for (const char* key : {"/residual_rms/gyro_rad_s", "/residual_rms/accel_m_s2"})
      b << "<td class=\"n\">" << Num(At(r, doc, at + key), at + key, 4) << "</td>";
    for (const auto& [key, scale] : std::vector<std::pair<std::string, double>>{
             {"/sigma/T_cam_imu_translation_m", 1e3}, {"/sigma/T_cam_imu_rotation_rad", 180 / M_PI}}) {
      b << "<td class=\"n\">";
      for (int k = 0; k < 3; ++k)
        b << (k ? " " : "") << Num(At(r, doc, at + key + "/" + std::to_string(k)), at + key + "/" + std::to_string(k), 2, scale);
      b << "</td>";
    }
    char delta[40];
    std::snprintf(delta, sizeof delta, "%.1f", At(r, doc, at + "/bic") - lowest_bic);
    b << "<td class=\"n\">" << Num(At(r, doc, at + "/sigma/timeshift_cam_imu_s"), at + "/sigma/timeshift_cam_imu_s", 2, 1e3)
      << "</td><td class=\"n\">" << delta << "</td></tr>\n";
    plots.push_back({name, PlotsIn(dir / name)});
  }
  b << "</table></div>\n";
  Figures(page, OverlaidPlots(plots));
  for (const auto& [name, sections] : plots) {
    if (!fs::exists(dir / name / "results.json")) continue;
    page.body() << "<a id=\"model-" << Anchor(name) << "\"></a>";
    CalibrationBody(page, dir / name, name + "/results.json", false, "Model " + name + ": ");
    Figures(page, sections, "Model " + name + ": ");
  }
}

// --- discover ------------------------------------------------------------------------------------

void DiscoveryBody(Page& page, const fs::path& dir) {
  const JsonFile file(dir, "discovery.json");
  const json& doc = file.doc;
  const JsonReader& r = file.reader;
  const json& steps = r.Array(doc, "", "steps");
  auto& b = page.body();
  page.Section("Discovery steps");
  b << "<div data-source=\"discovery.json\"><p>At each step every candidate effect is scored against the current "
       "model (score test: statistic, degrees of freedom, p-value adjusted for the number of candidates); the "
       "accepted one is added and fitted, and the measured gain checked against the predicted one.</p>\n";
  for (size_t i = 0; i < steps.size(); ++i) {
    const std::string at = "/steps/" + std::to_string(i);
    const json& st = steps[i];
    const json& model = r.Key(st, at, "model");
    std::string effects;
    for (const auto& e : r.Strings(r.Key(model, at + "/model", "effects"), at + "/model/effects"))
      effects += (effects.empty() ? "" : ", ") + e;
    b << "<h3>Step " << i + 1 << ": " << XmlEscape(r.String(r.Key(model, at + "/model", "imu_model"), at + "/model/imu_model"))
      << " with " << XmlEscape(effects.empty() ? std::string("no effects") : effects) << "</h3>\n<p>cost "
      << Num(At(r, doc, at + "/cost"), at + "/cost", 8) << ", BIC " << Num(At(r, doc, at + "/bic"), at + "/bic", 8) << ". Decision: "
      << XmlEscape(st.value("decision", "")) << "</p>\n";
    const json& cands = r.Key(st, at, "candidates");
    b << "<table class=\"candidates\"><tr><th>candidate</th><th class=\"n\">statistic</th><th class=\"n\">dof</th>"
         "<th class=\"n\">log10 p</th><th class=\"n\">log10 p adjusted</th><th class=\"n\">predicted gain</th></tr>\n";
    std::vector<std::string> accepted;
    // "accepted": one effect's name, or several, or null.
    if (st.contains("accepted") && st["accepted"].is_string()) accepted = {r.String(st["accepted"], at + "/accepted")};
    if (st.contains("accepted") && st["accepted"].is_array()) accepted = r.Strings(st["accepted"], at + "/accepted");
    for (size_t c = 0; c < cands.size(); ++c) {
      const std::string ca = at + "/candidates/" + std::to_string(c);
      const std::string effect = r.String(r.Key(cands[c], ca, "effect"), ca + "/effect");
      const bool acc = std::find(accepted.begin(), accepted.end(), effect) != accepted.end();
      b << "<tr" << (acc ? " style=\"font-weight:bold\"" : "") << "><td>" << XmlEscape(effect) << (acc ? " (accepted)" : "")
        << "</td><td class=\"n\">" << Num(At(r, doc, ca + "/statistic"), ca + "/statistic", 5) << "</td><td class=\"n\">"
        << Num(At(r, doc, ca + "/dof"), ca + "/dof") << "</td><td class=\"n\">" << Num(At(r, doc, ca + "/log10_p_value"), ca + "/log10_p_value", 4)
        << "</td><td class=\"n\">" << Num(At(r, doc, ca + "/log10_p_adjusted"), ca + "/log10_p_adjusted", 4) << "</td><td class=\"n\">"
        << Num(At(r, doc, ca + "/predicted_gain"), ca + "/predicted_gain", 5) << "</td></tr>\n";
    }
    b << "</table>\n";
    if (st.contains("measured_gain"))
      b << "<p>Measured with the accepted effect fitted: the cost changed by "
        << Num(At(r, doc, at + "/measured_gain/delta_cost"), at + "/measured_gain/delta_cost", 6) << ", the BIC by "
        << Num(At(r, doc, at + "/measured_gain/delta_bic"), at + "/measured_gain/delta_bic", 6) << ".</p>\n";
    const json& analysis = r.Key(st, at, "residual_analysis");
    if (analysis.contains("findings") && analysis["findings"].is_array() && !analysis["findings"].empty()) {
      b << "<ul>";
      for (const json& fnd : analysis["findings"]) b << "<li>" << XmlEscape(fnd.value("detail", "")) << "</li>";
      b << "</ul>\n";
    }
  }
  b << "</div>\n";
  Figures(page, PlotsIn(dir));
  if (fs::exists(dir / "final" / "results.json")) {
    CalibrationBody(page, dir / "final", "final/results.json", true, "Final model: ");
  }
}

// --- detect --------------------------------------------------------------------------------------

void DetectBody(Page& page, const fs::path& dir) {
  const JsonFile file(dir, "coverage.json");
  const json& doc = file.doc;
  const JsonReader& r = file.reader;
  const json& cams = r.Array(doc, "", "cameras");
  auto& b = page.body();
  page.Section("Detection and coverage");
  b << "<div data-source=\"coverage.json\"><table class=\"coverage\"><tr><th>camera</th><th class=\"n\">frames</th>"
       "<th class=\"n\">with target</th><th class=\"n\">with pose</th><th class=\"n\">corners</th>"
       "<th class=\"n\">regions covered</th></tr>\n";
  for (size_t i = 0; i < cams.size(); ++i) {
    const std::string at = "/cameras/" + std::to_string(i);
    b << "<tr><td>" << XmlEscape(r.String(r.Key(cams[i], at, "camera"), at + "/camera")) << "</td>";
    for (const char* key : {"/frames", "/frames_with_target", "/frames_with_pose", "/corners"})
      b << "<td class=\"n\">" << Num(At(r, doc, at + key), at + key, 8) << "</td>";
    b << "<td class=\"n\">" << Num(At(r, doc, at + "/regions_covered"), at + "/regions_covered") << " / "
      << Num(At(r, doc, at + "/regions"), at + "/regions") << "</td></tr>\n";
  }
  b << "</table>\n";
  for (size_t i = 0; i < cams.size(); ++i)
    if (cams[i].contains("hints") && cams[i]["hints"].is_array() && !cams[i]["hints"].empty()) {
      b << "<p>Hints for " << XmlEscape(cams[i].value("camera", "")) << ":</p><ul>";
      for (const auto& h : r.Strings(cams[i]["hints"], "/cameras/" + std::to_string(i) + "/hints")) b << "<li>" << XmlEscape(h) << "</li>";
      b << "</ul>\n";
    }
  b << "</div>\n";
  Figures(page, PlotsIn(dir));
}

// --- calibrate-cameras ---------------------------------------------------------------------------

void CameraCalibrationBody(Page& page, const fs::path& dir) {
  const JsonFile file(dir, "cameras.json");
  const json& doc = file.doc;
  const JsonReader& r = file.reader;
  const json& cams = r.Key(doc, "", "cameras");
  if (!cams.is_object()) r.Fail("/cameras", "must be an object");
  auto& b = page.body();
  page.Section("Camera calibration");
  b << "<div data-source=\"cameras.json\"><p>Intrinsics, distortion and the cameras' transforms from target views, "
       "without an IMU: " << Num(At(r, doc, "/views"), "/views", 8) << " views of the rig. Sigmas are 1-sigma, from "
       "the information matrix with each camera's corner noise estimated from its residuals; the rejected corners "
       "(rejected-corners.csv) are those a robust fit leaves beyond the outlier test.</p>\n"
       "<table class=\"cameras\"><tr><th>camera</th><th>model</th><th class=\"n\">frames used</th>"
       "<th class=\"n\">corners</th><th class=\"n\">rejected</th><th class=\"n\">of them near the edges</th>"
       "<th class=\"n\">RMS [px]</th><th class=\"n\">RMS near the edges [px]</th><th class=\"n\">median [px]</th>"
       "<th class=\"n\">noise per axis [px]</th></tr>\n";
  for (const auto& [name, cam] : cams.items()) {
    const std::string at = "/cameras/" + name;
    b << "<tr><td>" << XmlEscape(name) << "</td><td>"
      << XmlEscape(r.String(r.Key(cam, at, "camera_model"), at + "/camera_model") + "-" +
                   r.String(r.Key(cam, at, "distortion_model"), at + "/distortion_model"))
      << "</td><td class=\"n\">" << Num(At(r, doc, at + "/frames_used"), at + "/frames_used", 8) << " / "
      << Num(At(r, doc, at + "/frames"), at + "/frames", 8) << "</td>";
    for (const char* key : {"/corners_used", "/corners_rejected", "/reprojection_px/edge_rejected"})
      b << "<td class=\"n\">" << Num(At(r, doc, at + key), at + key, 8) << "</td>";
    for (const char* key : {"/reprojection_px/rms", "/reprojection_px/edge_rms", "/reprojection_px/median", "/sigma_px"})
      b << "<td class=\"n\">" << Num(At(r, doc, at + key), at + key, 3) << "</td>";
    b << "</tr>\n";
  }
  b << "</table>\n";
  for (const auto& [name, cam] : cams.items()) {
    const std::string at = "/cameras/" + name;
    b << "<h3>" << XmlEscape(name) << "</h3>\n<table class=\"parameters\"><tr><th>parameter</th><th class=\"n\">value</th>"
         "<th class=\"n\">sigma</th></tr>\n";
    for (const auto& [key, label] : {std::pair<const char*, const char*>{"intrinsics", "intrinsics"},
                                     {"distortion_coeffs", "distortion_coeffs"}}) {
      const json& v = r.Array(cam, at, key);
      for (size_t i = 0; i < v.size(); ++i) {
        const std::string p = at + "/" + key + "/" + std::to_string(i), ps = at + "/" + key + "_sigma/" + std::to_string(i);
        b << "<tr><td>" << label << "[" << i << "]</td><td class=\"n\">" << Num(At(r, doc, p), p, 8)
          << "</td><td class=\"n\">" << Num(At(r, doc, ps), ps, 3) << "</td></tr>\n";
      }
    }
    if (cam.contains("T_cn_cnm1")) {
      for (int i = 0; i < 3; ++i) {
        const std::string p = at + "/T_cn_cnm1/" + std::to_string(i) + "/3", ps = at + "/T_cn_cnm1_sigma/translation_m/" + std::to_string(i);
        b << "<tr><td>T_cn_cnm1 translation " << "xyz"[i] << " [mm]</td><td class=\"n\">" << Num(At(r, doc, p), p, 6, 1e3)
          << "</td><td class=\"n\">" << Num(At(r, doc, ps), ps, 3, 1e3) << "</td></tr>\n";
      }
      for (int i = 0; i < 3; ++i) {
        const std::string ps = at + "/T_cn_cnm1_sigma/rotation_rad/" + std::to_string(i);
        b << "<tr><td>T_cn_cnm1 rotation about " << "xyz"[i] << " [deg]</td><td class=\"n\">(matrix in cameras.json)</td>"
          << "<td class=\"n\">" << Num(At(r, doc, ps), ps, 3, 180.0 / M_PI) << "</td></tr>\n";
      }
      b << "<tr><td>baseline [mm]</td><td class=\"n\">" << Num(At(r, doc, at + "/baseline_m"), at + "/baseline_m", 6, 1e3)
        << "</td><td></td></tr>\n";
    }
    b << "</table>\n";
    if (cam.contains("hints") && cam["hints"].is_array() && !cam["hints"].empty()) {
      b << "<ul>";
      for (const auto& h : r.Strings(cam["hints"], at + "/hints")) b << "<li>" << XmlEscape(h) << "</li>";
      b << "</ul>\n";
    }
  }
  b << "</div>\n";
}

// --- merge (fleet) --------------------------------------------------------------------------------

void FleetBody(Page& page, const fs::path& dir) {
  const JsonFile file(dir, "fleet.json");
  const json& doc = file.doc;
  const JsonReader& r = file.reader;
  const json& rigs = r.Array(doc, "", "rigs");
  auto& b = page.body();
  page.Section("Fleet");
  b << "<div data-source=\"fleet.json\"><p>Every rig of the batch. A rig is flagged with the parameter named where "
       "it lies off the fleet's median by more than 4 times what the fleet's spread (1.4826 x the median absolute "
       "deviation) and its own sigma together explain.</p>\n<table class=\"fleet\"><tr><th>rig</th><th>status</th>"
       "<th>flags</th><th>causes</th><th>error</th></tr>\n";
  for (size_t i = 0; i < rigs.size(); ++i) {
    const std::string at = "/rigs/" + std::to_string(i);
    b << "<tr><td>" << XmlEscape(r.String(r.Key(rigs[i], at, "name"), at + "/name")) << "</td><td>"
      << XmlEscape(r.String(r.Key(rigs[i], at, "status"), at + "/status")) << "</td><td>";
    const json& flags = r.Array(rigs[i], at, "flags");
    for (size_t k = 0; k < flags.size(); ++k) {
      const std::string fa = at + "/flags/" + std::to_string(k);
      b << "<span title=\"" << XmlEscape(r.String(r.Key(flags[k], fa, "reason"), fa + "/reason")) << "\">"
        << XmlEscape(r.String(r.Key(flags[k], fa, "parameter"), fa + "/parameter")) << "</span> ";
    }
    b << "</td><td>";
    for (const auto& c : r.Strings(r.Key(rigs[i], at, "causes"), at + "/causes")) b << XmlEscape(c) << " ";
    b << "</td><td>" << XmlEscape(r.String(r.Key(rigs[i], at, "error"), at + "/error")) << "</td></tr>\n";
  }
  b << "</table>\n<table class=\"fleet-parameters\"><tr><th>parameter</th><th class=\"n\">component</th>"
       "<th class=\"n\">median</th><th class=\"n\">spread</th></tr>\n";
  const json& fleet = r.Key(doc, "", "fleet");
  for (const auto& [name, entry] : fleet.items()) {
    const std::string at = "/fleet/" + name;
    const json& spread = r.Array(entry, at, "spread");
    const json& median = r.Array(entry, at, "median");
    const bool rotation = median.size() == 4 && spread.size() == 3;
    for (size_t k = 0; k < spread.size(); ++k) {
      const std::string pm = at + "/median/" + std::to_string(k), ps = at + "/spread/" + std::to_string(k);
      b << "<tr><td>" << XmlEscape(name) << "</td><td class=\"n\">" << k << "</td><td class=\"n\">"
        << (rotation ? std::string("(quaternion in fleet.json)") : Num(At(r, doc, pm), pm, 6)) << "</td><td class=\"n\">"
        << Num(At(r, doc, ps), ps, 3) << "</td></tr>\n";
    }
  }
  b << "</table>\n";
  const auto shared = r.Strings(r.Key(doc, "", "shared_causes"), "/shared_causes");
  if (!shared.empty()) {
    b << "<p>Causes most of the fleet shares (the product's, not a rig's):";
    for (const auto& c : shared) b << " " << XmlEscape(c);
    b << "</p>\n";
  }
  b << "</div>\n";
  Figures(page, PlotsIn(dir));
}

// --- study ---------------------------------------------------------------------------------------

// The "parameters" rows of study.json or of one model of model-study.json, at `at`.
void StudyRows(Page& page, const JsonReader& r, const json& doc, const std::string& at) {
  const json& rows = r.Array(doc.at(json::json_pointer(at.empty() ? "" : at)), at, "parameters");
  auto& b = page.body();
  b << "<table class=\"study\"><tr><th>parameter</th><th>unit</th><th class=\"n\">trials</th>"
       "<th class=\"n\">mean error</th><th class=\"n\">std error</th><th class=\"n\">RMS error</th>"
       "<th class=\"n\">mean sigma</th><th class=\"n\">mean (error/sigma)^2</th><th class=\"n\">within 4 sigma [%]</th></tr>\n";
  for (size_t i = 0; i < rows.size(); ++i) {
    const std::string ra = at + "/parameters/" + std::to_string(i);
    const double scale = rows[i].contains("scale") ? r.FiniteNumber(rows[i]["scale"], ra + "/scale") : 1.0;
    b << "<tr><td>" << XmlEscape(r.String(r.Key(rows[i], ra, "name"), ra + "/name")) << "</td><td>"
      << XmlEscape(rows[i].value("unit", "SI")) << "</td><td class=\"n\">" << Num(At(r, doc, ra + "/n"), ra + "/n", 10) << "</td>";
    for (const char* key : {"/mean_error", "/std_error", "/rms_error", "/mean_sigma"})
      b << "<td class=\"n\">" << Num(At(r, doc, ra + key), ra + key, 4, scale) << "</td>";
    b << "<td class=\"n\">" << Num(At(r, doc, ra + "/mean_squared_z"), ra + "/mean_squared_z", 3) << "</td><td class=\"n\">"
      << Num(At(r, doc, ra + "/within_4_sigma"), ra + "/within_4_sigma", 4, 100) << "</td></tr>\n";
  }
  b << "</table>\n";
}

void StudyBody(Page& page, const fs::path& dir) {
  auto& b = page.body();
  const char* intro = "<p>Each trial simulates the scenario with its own noise and calibrates it. Per parameter: the "
                      "error against the truth over the trials, the estimator's mean sigma, and the mean squared "
                      "normalised error (1 when the sigmas are consistent; the 2013 paper's NEES per parameter).</p>\n";
  if (fs::exists(dir / "model-study.json")) {
    const JsonFile file(dir, "model-study.json");
    const json& doc = file.doc;
    const JsonReader& r = file.reader;
    const json& models = r.Array(doc, "", "models");
    page.Section("Study: models side by side");
    b << "<div data-source=\"model-study.json\">" << intro;
    for (size_t i = 0; i < models.size(); ++i) {
      const std::string at = "/models/" + std::to_string(i);
      b << "<h3>" << XmlEscape(r.String(r.Key(models[i], at, "imu_model"), at + "/imu_model")) << ": "
        << Num(At(r, doc, at + "/trials"), at + "/trials", 10) << " trials, " << Num(At(r, doc, at + "/failures"), at + "/failures", 10)
        << " failed</h3>\n";
      StudyRows(page, r, doc, at);
    }
    b << "</div>\n";
  } else if (fs::exists(dir / "study.json")) {
    const JsonFile file(dir, "study.json");
    const json& doc = file.doc;
    const JsonReader& r = file.reader;
    page.Section("Study");
    b << "<div data-source=\"study.json\">" << intro << "<p>" << Num(At(r, doc, "/trials"), "/trials", 10) << " trials, "
      << Num(At(r, doc, "/failures"), "/failures", 10) << " failed.</p>\n";
    StudyRows(page, r, doc, "");
    b << "</div>\n";
  }
  if (fs::exists(dir / "discovery-study.json")) {
    const JsonFile file(dir, "discovery-study.json");
    const json& doc = file.doc;
    const JsonReader& r = file.reader;
    const json& rows = r.Array(doc, "", "rows");
    page.Section("Discovery study");
    b << "<div data-source=\"discovery-study.json\"><p>Discovery on simulated recordings with the effect <b>"
      << XmlEscape(doc.value("expected", "")) << "</b> hidden at each scale: how often discovery named any cause, the "
      << "expected one first, and exactly the expected one.</p>\n<table class=\"discovery-study\"><tr><th class=\"n\">scale</th>"
         "<th class=\"n\">trials</th><th class=\"n\">failures</th><th class=\"n\">any cause</th>"
         "<th class=\"n\">expected first</th><th class=\"n\">exactly expected</th></tr>\n";
    for (size_t i = 0; i < rows.size(); ++i) {
      const std::string at = "/rows/" + std::to_string(i);
      b << "<tr>";
      for (const char* key : {"/scale", "/trials", "/failures", "/any_cause", "/first_expected", "/exactly_expected"})
        b << "<td class=\"n\">" << Num(At(r, doc, at + key), at + key, 6) << "</td>";
      b << "</tr>\n";
    }
    b << "</table></div>\n";
  }
  Figures(page, PlotsIn(dir));
}

}  // namespace

std::string RenderHtmlReport(const std::string& dir_name, const HtmlReportOptions& options) {
  const fs::path dir(dir_name);
  if (!fs::is_directory(dir)) VICAL_THROW(dir_name << ": not a folder");
  auto has = [&](const char* f) { return fs::exists(dir / f); };
  std::string title, subtitle = "Output folder " + dir_name;
  if (has("discovery.json")) {
    Page page("vical discover: model discovery");
    DiscoveryBody(page, dir);
    return page.Finish(subtitle, options.generator);
  }
  if (has("comparison.json")) {
    Page page("vical compare: model comparison");
    CompareBody(page, dir);
    return page.Finish(subtitle, options.generator);
  }
  if (has("results.json")) {
    Page page(has("ingest.json") ? "vical ingest: live calibration" : "vical calibrate: camera-IMU calibration");
    CalibrationBody(page, dir, "results.json", true);
    return page.Finish(subtitle, options.generator);
  }
  if (has("fleet.json")) {
    Page page("vical merge: fleet table");
    FleetBody(page, dir);
    return page.Finish(subtitle, options.generator);
  }
  if (has("cameras.json")) {
    Page page("vical calibrate-cameras: camera calibration");
    CameraCalibrationBody(page, dir);
    if (has("coverage.json")) DetectBody(page, dir);
    return page.Finish(subtitle, options.generator);
  }
  if (has("study.json") || has("model-study.json") || has("discovery-study.json")) {
    Page page("vical study: Monte Carlo study");
    StudyBody(page, dir);
    return page.Finish(subtitle, options.generator);
  }
  if (has("coverage.json")) {
    Page page("vical detect: target detection and coverage");
    DetectBody(page, dir);
    return page.Finish(subtitle, options.generator);
  }
  VICAL_THROW(dir_name << ": no results.json, comparison.json, discovery.json, cameras.json, fleet.json, coverage.json or study JSON here; "
                        "nothing to report");
}

std::string WriteHtmlReport(const std::string& dir, const HtmlReportOptions& options) {
  const std::string path = (fs::path(dir) / "report.html").string();
  WriteFileAtomically(path, RenderHtmlReport(dir, options));
  return path;
}

}  // namespace vical

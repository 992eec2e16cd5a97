#include "core/pipeline/fit_plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/diagnostics/coverage.h"
#include "core/diagnostics/residual_report.h"
#include "core/solver/solver.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {
namespace {

const char* kAxisColours[3] = {"#d62728", "#2ca02c", "#1f77b4"};
const char* kAxes[3] = {"x", "y", "z"};

// The first and last IMU sample a factor uses: the first is the time origin of every plot over
// time (the residual analysis' series start there too).
std::pair<int64_t, int64_t> ImuFactorTimes(const EstimatorGraph& graph) {
  int64_t first = std::numeric_limits<int64_t>::max(), last = std::numeric_limits<int64_t>::min();
  for (const Factor& f : graph.factors())
    if (f.kind == "gyroscope" || f.kind == "accelerometer") first = std::min(first, f.t_ns), last = std::max(last, f.t_ns);
  return {first, last};
}

// How far the biases of one sensor moved from their first value over the time the IMU factors
// cover, with the band a random walk of the imu.yaml density stays inside.
Plot BiasPlot(const UniformBSpline& bias, const std::string& sensor, double random_walk, const std::string& unit,
              int64_t t_begin_ns, int64_t t_end_ns, int64_t t0_ns, double step_s) {
  Plot p;
  p.name = sensor + "-bias";
  p.options = {sensor + " bias: change since the start", "time [s]", unit};
  p.options.height = 280;
  const int64_t step_ns = std::max<int64_t>(1, SecondsToNs(step_s));
  t_begin_ns = std::max(t_begin_ns, bias.t0_ns());
  t_end_ns = std::min(t_end_ns, bias.end_ns() - 1);
  std::vector<double> t;
  std::vector<Eigen::Vector3d> b;
  for (int64_t tn = t_begin_ns; tn <= t_end_ns; tn += step_ns) {
    t.push_back(NsToSeconds(tn - t0_ns));
    b.push_back(bias.Evaluate(tn).head<3>());
  }
  if (t.empty()) return p;
  if (random_walk > 0) {
    PlotSeries band;
    band.style = SeriesStyle::kBand;
    band.color = "#7f7f7f";
    band.label = "+-3 sigma random walk";
    for (size_t i = 0; i < t.size(); ++i) {
      const double half = 3 * random_walk * std::sqrt(t[i] - t.front());
      band.x.push_back(t[i]);
      band.y.push_back(-half);
      band.y_hi.push_back(half);
    }
    p.series.push_back(std::move(band));
  }
  for (int k = 0; k < 3; ++k) {
    PlotSeries line;
    line.color = kAxisColours[k];
    line.label = kAxes[k];
    for (size_t i = 0; i < t.size(); ++i) {
      line.x.push_back(t[i]);
      line.y.push_back(b[i][k] - b.front()[k]);
    }
    p.series.push_back(std::move(line));
  }
  char caption[600];
  std::snprintf(caption, sizeof caption,
                "The estimated %s bias per axis minus its value at the start (%.4g, %.4g, %.4g %s), and the +-3 sigma "
                "band of a random walk with imu.yaml's density (%.3g %s*sqrt(s)) started there: a bias that leaves "
                "the band drifts faster than the noise model says.",
                sensor.c_str(), b.front().x(), b.front().y(), b.front().z(), unit.c_str(), random_walk, unit.c_str());
  p.caption = caption;
  return p;
}

Plot SampleIntervalPlot(const ImuStream& imu, int64_t t0_ns) {
  std::vector<double> t, dt_ms;
  for (size_t i = 1; i < imu.samples.size(); ++i) {
    t.push_back(NsToSeconds(imu.samples[i].t_ns - t0_ns));
    dt_ms.push_back(NsToSeconds(imu.samples[i].t_ns - imu.samples[i - 1].t_ns) * 1e3);
  }
  Plot p;
  p.name = "imu-sample-intervals";
  p.options = {"IMU sample intervals", "time [s]", "interval [ms]"};
  p.options.height = 260;
  PlotSeries s;
  s.label = "interval";
  EnvelopeDecimate(t, dt_ms, 1000, &s.x, &s.y);
  p.series.push_back(s);
  std::vector<double> sorted = dt_ms;
  double median = NAN;
  if (!sorted.empty()) {
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    median = sorted[sorted.size() / 2];
    PlotSeries nominal;
    nominal.label = "median";
    nominal.color = "#000000";
    nominal.dashed = true;
    nominal.x = {t.front(), t.back()};
    nominal.y = {median, median};
    p.series.push_back(nominal);
  }
  char caption[300];
  std::snprintf(caption, sizeof caption,
                "The time between consecutive IMU samples (drawn as each 1/1000 of the recording's minimum and "
                "maximum) and their median, %.4g ms: spikes are dropped samples, a spread is a jittery clock.",
                median);
  p.caption = caption;
  return p;
}

// A sensor plugin's stream: its factors' whitened residuals per field over time, with the +-3 band
// of the configured noise, one plot per factor kind of the stream ("mag0.magnetometer").
void AddSensorStreamSections(const Dataset& dataset, const EstimatorGraph& graph, int64_t t0_ns,
                             std::vector<PlotSection>* sections) {
  static const char* kColours[] = {"#d62728", "#2ca02c", "#1f77b4", "#9467bd", "#ff7f0e", "#8c564b"};
  for (const SensorStream& stream : dataset.sensors) {
    std::vector<std::string> kinds;
    for (const Factor& f : graph.factors())
      if (f.kind.rfind(stream.name + ".", 0) == 0 && std::find(kinds.begin(), kinds.end(), f.kind) == kinds.end())
        kinds.push_back(f.kind);
    PlotSection section;
    section.title = "Sensor " + stream.name + " (" + stream.type + ")";
    std::string text;
    for (const std::string& kind : kinds) {
      const auto residuals = EvaluateResiduals(graph, kind);
      const auto& factors = graph.factors();
      const size_t dim = stream.fields.size();
      std::vector<double> t;
      std::vector<std::vector<double>> r(dim);
      std::vector<double> sum_sq(dim, 0);
      for (size_t i = 0; i < factors.size(); ++i) {
        if (factors[i].kind != kind || residuals[i].size() != dim) continue;
        t.push_back(NsToSeconds(factors[i].t_ns - t0_ns));
        for (size_t k = 0; k < dim; ++k) {
          r[k].push_back(residuals[i][k]);
          sum_sq[k] += residuals[i][k] * residuals[i][k];
        }
      }
      if (t.empty()) continue;
      std::vector<size_t> order(t.size());
      for (size_t i = 0; i < order.size(); ++i) order[i] = i;
      std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return t[a] < t[b]; });
      Plot p;
      p.name = kind + "-residuals";
      p.options = {kind + ": whitened residuals", "time [s]", "residual / sigma"};
      p.options.symmetric_y = true;
      PlotSeries band;
      band.style = SeriesStyle::kBand;
      band.color = "#7f7f7f";
      band.label = "+-3 sigma";
      band.x = {t[order.front()], t[order.back()]};
      band.y = {-3, -3};
      band.y_hi = {3, 3};
      p.series.push_back(band);
      std::vector<double> ts;
      for (size_t i : order) ts.push_back(t[i]);
      char rms[200];
      std::string per_field;
      for (size_t k = 0; k < dim; ++k) {
        std::vector<double> y;
        for (size_t i : order) y.push_back(r[k][i]);
        PlotSeries line;
        line.label = stream.fields[k].substr(0, stream.fields[k].find(" ["));  // whitened: no unit
        line.color = kColours[k % (sizeof kColours / sizeof *kColours)];
        EnvelopeDecimate(ts, y, 1000, &line.x, &line.y);
        p.series.push_back(std::move(line));
        std::snprintf(rms, sizeof rms, "%s%s %.3f", per_field.empty() ? "" : ", ", stream.fields[k].c_str(),
                      std::sqrt(sum_sq[k] / static_cast<double>(t.size())));
        per_field += rms;
      }
      p.caption = "Predicted minus measured, per field, divided by the noise the stream's configuration gives (drawn "
                  "as each 1/1000 of the recording's minimum and maximum), and the +-3 sigma band: a model that "
                  "explains the stream leaves white noise of RMS 1 inside it; structure over time is what it misses.";
      section.plots.push_back(std::move(p));
      text += (text.empty() ? "" : " ") + std::to_string(t.size()) + " samples in " + kind +
              "; normalised RMS per field: " + per_field + ".";
    }
    if (section.plots.empty()) continue;
    section.text = text;
    sections->push_back(std::move(section));
  }
}

}  // namespace

void FitPlotOptions::Check() const {
  if (max_scatter_points < 1) VICAL_THROW("fit plots: max_scatter_points must be at least 1");
  if (region_cols < 1 || region_rows < 1) VICAL_THROW("fit plots: the region grid needs at least one cell");
  if (min_corners_per_region < 1) VICAL_THROW("fit plots: min_corners_per_region must be at least 1");
  if (!(bias_step_s > 0)) VICAL_THROW("fit plots: bias_step_s must be positive");
}

std::vector<CalibrationReport::CameraFindings> CameraErrorFindingsOf(const Dataset& dataset, const FittedCalibration& fit) {
  std::vector<CalibrationReport::CameraFindings> out;
  if (!fit.camera_error || !fit.problem) return out;
  for (int k = 0; k < fit.problem->num_cameras() && k < static_cast<int>(fit.rig.size()); ++k) {
    const CameraStream& camera = dataset.cameras.at(fit.rig[k]);
    const CalibrationVariables& vars = fit.problem->camera_variables(k);
    CameraErrorOptions options = fit.profile.estimation.camera;
    options.kind = vars.camera_prefix + fit.camera_error->factor_kind();
    CameraErrorFindings f = fit.camera_error->Findings(camera, *dataset.target, vars, fit.problem->graph(), options);
    if (!f.figures.empty() || !f.outlying_rule.empty()) out.push_back({camera.name, std::move(f)});
  }
  return out;
}

std::vector<PlotSection> CalibrationPlots(const Dataset& dataset, const FittedCalibration& fit,
                                          const ResidualAnalysis* analysis, const FitPlotOptions& o) {
  o.Check();
  ResidualAnalysis own;
  if (!analysis) {
    own = AnalyzeResiduals(*fit.problem, dataset.imu);
    analysis = &own;
  }
  const EstimatorGraph& graph = fit.problem->graph();
  const auto [t0_ns, t_last_ns] = ImuFactorTimes(graph);
  std::vector<PlotSection> sections;

  // IMU sensors: the residual plots, and the bias.
  const std::vector<Plot> residual_plots = ResidualPlots(*analysis);
  for (const char* sensor : {"gyroscope", "accelerometer"}) {
    PlotSection s;
    s.title = std::string(sensor) == "gyroscope" ? "Gyroscope" : "Accelerometer";
    const std::string prefix = std::string(sensor) + "-";
    for (const Plot& p : residual_plots)
      if (p.name.rfind(prefix, 0) == 0) s.plots.push_back(p);
    if (s.plots.empty()) continue;
    const bool gyro = std::string(sensor) == "gyroscope";
    s.plots.push_back(BiasPlot(gyro ? fit.problem->gyro_bias() : fit.problem->accel_bias(), sensor,
                               gyro ? dataset.imu.noise.gyroscope_random_walk : dataset.imu.noise.accelerometer_random_walk,
                               gyro ? "rad/s" : "m/s^2", t0_ns, t_last_ns, t0_ns, o.bias_step_s));
    const AxisResiduals* x = analysis->Find(sensor, "x");
    char text[300];
    std::snprintf(text, sizeof text,
                  "%ld samples per axis; the residuals are predicted minus measured, whitened by the noise model's "
                  "sigma where the plot says so.",
                  x ? x->n : 0L);
    s.text = text;
    sections.push_back(std::move(s));
  }
  if (dataset.imu.samples.size() > 1)
    sections.push_back({"IMU timing", "", {SampleIntervalPlot(dataset.imu, t0_ns)}});
  AddSensorStreamSections(dataset, graph, t0_ns, &sections);

  // The camera: reprojection errors.
  const CameraStream& cam = dataset.cameras[fit.camera_index];
  double sigma_px = 1;
  for (const Factor& f : graph.factors())
    if (f.kind == "reprojection") {
      sigma_px = f.sigma;
      break;
    }
  const std::vector<FrameResiduals> frames = CornerResidualsByFrame(dataset, fit);
  long corners = 0;
  for (const auto& f : frames) corners += static_cast<long>(f.whitened.size() / 2);
  if (corners > 0) {
    PlotSection s;
    s.title = "Camera " + cam.name + ": reprojection";
    const long stride = std::max<long>(1, (corners + o.max_scatter_points - 1) / o.max_scatter_points);
    PlotSeries scatter, circle, frame_rms;
    scatter.style = SeriesStyle::kPoints;
    scatter.label = stride > 1 ? "every " + std::to_string(stride) + "th corner" : "corners";
    frame_rms.style = SeriesStyle::kPoints;
    frame_rms.label = "frame";
    const int cols = o.region_cols, rows = o.region_rows;
    std::vector<double> sum(static_cast<size_t>(cols) * rows, 0.0);
    std::vector<int> count(sum.size(), 0);
    long k = 0;
    const double timeshift = fit.problem->timeshift_cam_imu_s();
    for (const auto& f : frames) {
      const auto& obs = cam.frames[f.frame_index].corners;
      double sq = 0;
      for (size_t c = 0; c < obs.size(); ++c, ++k) {
        const double eu = sigma_px * f.whitened[2 * c], ev = sigma_px * f.whitened[2 * c + 1];
        sq += eu * eu + ev * ev;
        if (k % stride == 0) scatter.x.push_back(eu), scatter.y.push_back(ev);
        const int cx = std::clamp(static_cast<int>(obs[c].uv.x() / cam.model->width() * cols), 0, cols - 1);
        const int cy = std::clamp(static_cast<int>(obs[c].uv.y() / cam.model->height() * rows), 0, rows - 1);
        sum[static_cast<size_t>(cy) * cols + cx] += std::sqrt(eu * eu + ev * ev);
        ++count[static_cast<size_t>(cy) * cols + cx];
      }
      frame_rms.x.push_back(NsToSeconds(cam.frames[f.frame_index].t_ns - t0_ns) + timeshift);
      frame_rms.y.push_back(std::sqrt(sq / std::max<size_t>(1, obs.size())));
    }
    circle.label = "3 sigma";
    circle.color = "#000000";
    circle.dashed = true;
    for (int a = 0; a <= 72; ++a) {
      circle.x.push_back(3 * sigma_px * std::cos(a * M_PI / 36));
      circle.y.push_back(3 * sigma_px * std::sin(a * M_PI / 36));
    }
    PlotOptions so{cam.name + ": reprojection errors", "error u [px]", "error v [px]"};
    so.width = 560, so.height = 480, so.equal_aspect = true;
    char caption[700];
    std::snprintf(caption, sizeof caption,
                  "Reprojection error (predicted - detected) of %ld corners%s, and the circle of radius 3 sigma "
                  "(sigma = %.3g px per component, the fit's weight): 98.9 %% of Gaussian errors of that sigma "
                  "fall inside.",
                  corners, stride > 1 ? (", every " + std::to_string(stride) + "th drawn").c_str() : "", sigma_px);
    s.plots.push_back({cam.name + "-reprojection-scatter", {scatter, circle}, so, caption, std::nullopt});

    Heatmap h;
    h.cols = cols, h.rows = rows;
    h.x0 = 0, h.x1 = cam.model->width(), h.y0 = 0, h.y1 = cam.model->height();
    h.value_label = "mean |e| [px]";
    std::vector<double> finite;
    for (size_t c = 0; c < sum.size(); ++c) {
      h.values.push_back(count[c] >= o.min_corners_per_region ? sum[c] / count[c] : NAN);
      if (std::isfinite(h.values.back())) finite.push_back(h.values.back());
    }
    // A few sparse cells at the image corners can be ten times the rest: the colours span the
    // cells up to the 95th percentile, the ones above drawn in the top colour.
    if (!finite.empty()) {
      std::sort(finite.begin(), finite.end());
      h.colour_max = finite[static_cast<size_t>(0.95 * (finite.size() - 1))];
    }
    PlotOptions ho{cam.name + ": mean reprojection error by image region", "u [px]", "v [px]"};
    ho.width = 640;
    ho.height = std::clamp(static_cast<int>(75 + 470.0 * cam.model->height() / std::max(1, cam.model->width())), 200, 700);
    std::snprintf(caption, sizeof caption,
                  "The mean length of the reprojection error of the corners in each of %d x %d image regions (grey: "
                  "fewer than %d corners; the top colour: the 95th percentile of the regions and above). Gaussian noise of sigma %.3g px per component gives %.3g px everywhere; a "
                  "pattern (larger towards the borders, one side) is a lens model that does not fit.",
                  cols, rows, o.min_corners_per_region, sigma_px, sigma_px * std::sqrt(M_PI / 2));
    s.plots.push_back({cam.name + "-reprojection-by-region", {}, ho, caption, h});

    PlotOptions to{cam.name + ": reprojection RMS per frame", "time [s]", "RMS [px]"};
    to.height = 260;
    PlotSeries expected;
    expected.label = "sigma * sqrt(2)";
    expected.color = "#000000";
    expected.dashed = true;
    if (!frame_rms.x.empty()) {
      expected.x = {*std::min_element(frame_rms.x.begin(), frame_rms.x.end()),
                    *std::max_element(frame_rms.x.begin(), frame_rms.x.end())};
      expected.y = {sigma_px * std::sqrt(2.0), sigma_px * std::sqrt(2.0)};
    }
    s.plots.push_back({cam.name + "-reprojection-per-frame", {frame_rms, expected}, to,
                       "Each frame's RMS reprojection error over its corners (length of the 2-D error) at the frame's "
                       "time on the IMU clock, and the value Gaussian noise of the fit's sigma gives: frames far above "
                       "it are blurred, misdetected or badly timed.", std::nullopt});
    sections.push_back(std::move(s));
  }

  // Coverage of the frames the calibration saw.
  if (dataset.target) {
    const CameraCoverage coverage = AnalyzeCoverage(cam, *dataset.target, {}, &fit.report.init.frame_poses);
    PlotSection s{"Camera " + cam.name + ": coverage", "", CoveragePlots(coverage)};
    for (const std::string& hint : coverage.hints) s.text += (s.text.empty() ? "Hints: " : "; ") + hint;
    if (!s.plots.empty()) sections.push_back(std::move(s));
  }
  return sections;
}

}  // namespace vical

#include "core/diagnostics/residual_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/io/svg_plot.h"

namespace vical {

namespace {
std::string Fixed3(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f", v);
  return b;
}
}  // namespace

void WriteResidualFindingsJson(JsonWriter& w, const std::vector<ResidualFinding>& findings) {
  w.BeginArray();
  for (const auto& f : findings) {
    w.BeginObject();
    w.Key("cause").Value(f.cause);
    w.Key("sensor").Value(f.sensor);
    w.Key("detail").Value(f.detail);
    w.EndObject();
  }
  w.EndArray();
}


void WriteResidualAnalysisJson(JsonWriter& w, const ResidualAnalysis& a) {
  w.BeginObject();
  w.Key("axes").BeginArray();
  for (const AxisResiduals& ax : a.axes) {
    w.BeginObject();
    w.Key("sensor").Value(ax.sensor);
    w.Key("axis").Value(ax.axis);
    w.Key("n").Value(static_cast<long long>(ax.n));
    w.Key("rms").Value(ax.rms);
    w.Key("normalized_rms").Value(ax.normalized_rms);
    w.Key("outliers").Value(static_cast<long long>(ax.outliers));
    if (ax.ljung_box_lags > 0) {
      w.Key("lag1_autocorrelation").Value(ax.lag1_autocorrelation);
      w.Key("ljung_box").Value(ax.ljung_box);
      w.Key("ljung_box_lags").Value(ax.ljung_box_lags);
      w.Key("ljung_box_log10_p").Value(ax.ljung_box_log10_p);
    }
    if (!ax.spectrum.empty()) {
      w.Key("high_band_power").Value(ax.high_band_power);
      w.Key("spectrum").BeginArray();
      for (const auto& b : ax.spectrum) {
        w.BeginObject();
        w.Key("f_lo_hz").Value(b.f_lo_hz);
        w.Key("f_hi_hz").Value(b.f_hi_hz);
        w.Key("power").Value(b.power);
        w.EndObject();
      }
      w.EndArray();
    }
    if (!ax.correlations.empty()) {
      w.Key("correlations").BeginArray();
      for (const auto& c : ax.correlations) {
        w.BeginObject();
        w.Key("signal").Value(c.signal);
        w.Key("regressors").Value(c.regressors);
        w.Key("r2").Value(c.r2);
        w.Key("log10_p").Value(c.log10_p);
        w.EndObject();
      }
      w.EndArray();
    }
    w.EndObject();
  }
  w.EndArray();
  w.Key("findings");
  WriteResidualFindingsJson(w, a.findings);
  w.EndObject();
}

std::string DescribeCorrelations(const ResidualAnalysis& a, const std::string& sensor) {
  // A signal counts when it explains at least 1 % of an axis' residual variance with p < 1e-6.
  std::map<std::string, std::vector<std::pair<std::string, double>>> hits;  // signal -> (axis, r2)
  for (const AxisResiduals& ax : a.axes) {
    if (ax.sensor != sensor) continue;
    for (const auto& c : ax.correlations)
      if (c.r2 >= 0.01 && c.log10_p < -6) hits[c.signal].push_back({ax.axis, c.r2});
  }
  if (hits.empty()) return "";
  // Strongest signals first.
  std::vector<std::pair<double, std::string>> order;
  for (const auto& [signal, axes] : hits) {
    double best = 0;
    for (const auto& [axis, r2] : axes) best = std::max(best, r2);
    order.push_back({best, signal});
  }
  std::sort(order.rbegin(), order.rend());
  std::ostringstream os;
  os << "the " << sensor << " residual correlates with ";
  for (size_t i = 0; i < order.size() && i < 3; ++i) {
    const auto& axes = hits[order[i].second];
    os << (i ? "; with " : "") << order[i].second << " on the ";
    for (size_t k = 0; k < axes.size(); ++k) os << (k ? (k + 1 == axes.size() ? " and " : ", ") : "") << axes[k].first;
    os << (axes.size() > 1 ? " axes" : " axis") << " (R^2";
    for (const auto& [axis, r2] : axes) os << " " << Fixed3(r2);
    os << ")";
  }
  return os.str();
}

std::vector<Plot> ResidualPlots(const ResidualAnalysis& a) {
  const char* colors[3] = {"#d62728", "#2ca02c", "#1f77b4"};
  const char* axes[3] = {"x", "y", "z"};
  std::vector<Plot> plots;
  for (const auto& s : a.series) {
    if (s.t_s.empty()) continue;
    const std::string unit = s.sensor == "gyroscope" ? "rad/s" : "m/s^2";
    // Predicted versus measured, the first 10 s at full rate.
    Plot pm{s.sensor + "-predicted-vs-measured", {},
            {s.sensor + ": the model's prediction and the measurement (first 10 s)", "time [s]", unit, false, false, 900, 360},
            "The measured signal per axis (coloured) and the model's prediction of it from the fitted trajectory, "
            "biases and calibration (black), every sample of the first 10 s.", std::nullopt};
    for (int k = 0; k < 3; ++k) {
      PlotSeries m, p;
      m.label = std::string("measured ") + axes[k];
      p.label = k == 0 ? "predicted" : "";
      m.color = colors[k];
      p.color = "#000000";
      for (size_t i = 0; i < s.t_s.size() && s.t_s[i] <= 10.0; ++i) {
        m.x.push_back(s.t_s[i]);
        p.x.push_back(s.t_s[i]);
        m.y.push_back(s.measured[i][k]);
        p.y.push_back(s.predicted[i][k]);
      }
      pm.series.push_back(m);
      pm.series.push_back(p);
    }
    plots.push_back(std::move(pm));
    // Residuals per axis in physical units with the noise model's +-3 sigma.
    for (int k = 0; k < 3; ++k) {
      std::vector<double> r(s.whitened.size());
      for (size_t i = 0; i < r.size(); ++i) r[i] = s.sigma * s.whitened[i][k];
      PlotSeries band, line;
      band.label = "+-3 sigma";
      band.style = SeriesStyle::kBand;
      band.color = "#7f7f7f";
      band.x = {s.t_s.front(), s.t_s.back()};
      band.y = {-3 * s.sigma, -3 * s.sigma};
      band.y_hi = {3 * s.sigma, 3 * s.sigma};
      line.label = std::string("residual ") + axes[k];
      line.color = colors[k];
      EnvelopeDecimate(s.t_s, r, 1000, &line.x, &line.y);
      PlotOptions o{s.sensor + " residual, " + axes[k] + " axis (predicted - measured)", "time [s]", unit, false, false,
                    900, 240};
      o.symmetric_y = true;
      plots.push_back({s.sensor + "-residual-" + axes[k], {band, line}, o,
                       "The residual of every sample (drawn as each 1/1000 of the recording's minimum and maximum, so "
                       "no spike is lost) and the band of +-3 sigma of the noise model the fit weighted it with: "
                       "white noise of that sigma stays inside 99.7 % of the time.", std::nullopt});
    }
    // Histogram of whitened residuals against the unit Gaussian.
    std::vector<double> z;
    for (const auto& r : s.whitened)
      for (int k = 0; k < 3; ++k) z.push_back(r[k]);
    const int bins = 60;
    const double lo = -5, hi = 5, width = (hi - lo) / bins;
    PlotSeries h, gauss;
    h.label = "residuals";
    h.style = SeriesStyle::kSteps;
    gauss.label = "unit Gaussian";
    gauss.color = "#000000";
    std::vector<double> count(bins, 0.0);
    for (double v : z) {
      const int b = static_cast<int>(std::floor((v - lo) / width));
      if (b >= 0 && b < bins) count[b] += 1;
    }
    for (int b = 0; b < bins; ++b) {
      const double x = lo + (b + 0.5) * width;
      h.x.push_back(x);
      h.y.push_back(count[b] / (z.size() * width));
      gauss.x.push_back(x);
      gauss.y.push_back(std::exp(-0.5 * x * x) / std::sqrt(2 * M_PI));
    }
    plots.push_back({s.sensor + "-histogram", {h, gauss},
                     {s.sensor + " whitened residuals: histogram and unit Gaussian", "residual / sigma", "density"},
                     "The density of the whitened residuals (residual / sigma) of all three axes, residuals beyond "
                     "+-5 sigma not shown, against the unit Gaussian a calibrated noise model predicts.", std::nullopt});
  }
  // Spectra per IMU sensor.
  for (const char* sensor : {"gyroscope", "accelerometer"}) {
    std::vector<PlotSeries> sp;
    for (const AxisResiduals& ax : a.axes) {
      if (ax.sensor != sensor || ax.spectrum.empty()) continue;
      PlotSeries p;
      p.label = ax.axis;
      p.color = colors[ax.axis == "x" ? 0 : ax.axis == "y" ? 1 : 2];
      for (const auto& b : ax.spectrum) {
        p.x.push_back(std::sqrt(b.f_lo_hz * b.f_hi_hz));
        p.y.push_back(b.power);
      }
      sp.push_back(p);
    }
    if (sp.empty()) continue;
    PlotSeries one;
    one.label = "white, unit variance";
    one.color = "#000000";
    one.dashed = true;
    one.x = {sp[0].x.front(), sp[0].x.back()};
    one.y = {1.0, 1.0};
    sp.push_back(one);
    plots.push_back({std::string(sensor) + "-spectrum", sp,
                     {std::string(sensor) + " residual spectrum (whitened)", "frequency [Hz]", "power", true, true},
                     "Mean power of the whitened residual per log-spaced frequency band (Welch): white noise of "
                     "unit variance is flat at 1; a band above it is structure the model leaves. Below the pose "
                     "spline's bandwidth the spline absorbs part of the noise, so power below 1 there is expected.", std::nullopt});
  }
  return plots;
}

void WriteResidualPlots(const ResidualAnalysis& a, const std::string& dir, const std::string& prefix) {
  for (const Plot& p : ResidualPlots(a)) WriteSvgPlot(dir + "/" + prefix + "-" + p.name + ".svg", p);
}

}  // namespace vical

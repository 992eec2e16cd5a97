#include "core/diagnostics/coverage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/estimator/initializer.h"
#include "core/io/json_writer.h"
#include "core/io/svg_plot.h"
#include "core/util/error.h"

namespace vical {
namespace {

Histogram MakeHistogram(const std::vector<double>& values, double step) {
  Histogram h;
  h.step = step;
  if (values.empty()) return h;
  const auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  h.lo = std::floor(*lo / step) * step;
  h.counts.assign(static_cast<size_t>(std::floor((*hi - h.lo) / step)) + 1, 0);
  for (double v : values) ++h.counts[std::min(h.counts.size() - 1, static_cast<size_t>((v - h.lo) / step))];
  return h;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(std::lround(q * (v.size() - 1)))];
}

}  // namespace

CornerHeatMap::CornerHeatMap(std::string camera_name, int w, int h, int cell)
    : camera(std::move(camera_name)), width(w), height(h), cell_px(cell) {
  if (w < 1 || h < 1 || cell < 1)
    VICAL_THROW("camera '" << camera << "': a heat map needs a positive image size and cell (got " << w << " x " << h
                           << ", cell " << cell << " px)");
  cols = (width + cell_px - 1) / cell_px;
  rows = (height + cell_px - 1) / cell_px;
  counts.assign(static_cast<size_t>(cols) * rows, 0);
}

void CornerHeatMap::Add(const CameraFrame& f) {
  ++frames;
  if (f.corners.empty()) return;
  ++frames_with_target;
  for (const auto& k : f.corners) {
    const double u = k.uv.x() + 0.5, v = k.uv.y() + 0.5;  // pixel centres are at integers
    if (!(u >= 0 && v >= 0 && u < width && v < height)) continue;
    ++corners;
    ++counts[static_cast<size_t>(v / cell_px) * cols + static_cast<size_t>(u / cell_px)];
  }
}

Plot CornerHeatMapPlot(const CornerHeatMap& m, const std::string& caption) {
  Heatmap h;
  h.cols = m.cols, h.rows = m.rows;
  h.values.assign(m.counts.begin(), m.counts.end());
  for (double& v : h.values)
    if (v == 0) v = NAN;
  h.x0 = 0, h.x1 = m.cols * m.cell_px, h.y0 = 0, h.y1 = m.rows * m.cell_px;
  h.value_label = "corners";
  PlotOptions o{m.camera + ": where the corners fell", "u [px]", "v [px]"};
  o.width = 640;
  o.height = std::clamp(static_cast<int>(75 + 470.0 * h.y1 / std::max(1.0, h.x1)), 200, 700);
  return Plot{m.camera + "-coverage", {}, o, caption, std::move(h)};
}

void CoverageOptions::Check() const {
  if (heat_cell_px < 1 || coverage_cols < 1 || coverage_rows < 1 || min_corners_per_region < 1)
    VICAL_THROW("coverage: cell size, region grid and minimum corners must be positive");
  if (!(border_fraction > 0 && border_fraction < 0.5)) VICAL_THROW("coverage: border_fraction must be in (0, 0.5)");
}

CameraCoverage AnalyzeCoverage(const CameraStream& camera, const Target& target, const CoverageOptions& o,
                               const std::vector<FramePose>* known) {
  o.Check();
  std::vector<const FramePose*> known_pose(camera.frames.size(), nullptr);
  if (known)
    for (const FramePose& p : *known)
      if (p.frame_index >= 0 && p.frame_index < static_cast<int>(known_pose.size())) known_pose[p.frame_index] = &p;
  VICAL_CHECK(camera.model);
  CameraCoverage c;
  c.camera = camera.name;
  c.width = camera.model->width();
  c.height = camera.model->height();
  CornerHeatMap heat(c.camera, c.width, c.height, o.heat_cell_px);
  std::vector<int> regions(static_cast<size_t>(o.coverage_cols) * o.coverage_rows, 0);
  long border[4] = {0, 0, 0, 0};
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int id = 0; id < target.num_points(); ++id) centre += target.Point(id) / target.num_points();
  c.frames = static_cast<int>(camera.frames.size());
  for (size_t fi = 0; fi < camera.frames.size(); ++fi) {
    const CameraFrame& f = camera.frames[fi];
    heat.Add(f);
    if (f.corners.empty()) continue;
    ++c.frames_with_target;
    for (const auto& k : f.corners) {
      const double u = k.uv.x() + 0.5, v = k.uv.y() + 0.5;  // as CornerHeatMap::Add counts them
      if (!(u >= 0 && v >= 0 && u < c.width && v < c.height)) continue;
      ++regions[static_cast<size_t>(v * o.coverage_rows / c.height) * o.coverage_cols +
                static_cast<size_t>(u * o.coverage_cols / c.width)];
      border[0] += u < o.border_fraction * c.width;
      border[1] += u >= (1 - o.border_fraction) * c.width;
      border[2] += v < o.border_fraction * c.height;
      border[3] += v >= (1 - o.border_fraction) * c.height;
    }
    Pose T_target_cam;
    double rms = 0;
    bool posed = false;
    if (known_pose[fi] && known_pose[fi]->t_ns == f.t_ns) {
      T_target_cam = known_pose[fi]->T_target_cam;
      posed = known_pose[fi]->rms_px <= o.max_pnp_rms_px;
    } else {
      posed = EstimateFramePose(*camera.model, target, f, o.max_pnp_rms_px, &T_target_cam, &rms);
    }
    if (posed) {
      ++c.frames_with_pose;
      c.distance_m.push_back((T_target_cam.t - centre).norm());
      // The target is seen from its +z side: frontal when the optical axis points along -z_target.
      const double cos_angle = std::clamp(-T_target_cam.R.col(2).z(), -1.0, 1.0);
      c.view_angle_deg.push_back(std::acos(cos_angle) * 180.0 / M_PI);
    }
  }
  c.corners = heat.corners;
  c.heat_cell_px = heat.cell_px;
  c.heat_cols = heat.cols;
  c.heat_rows = heat.rows;
  c.heat = std::move(heat.counts);
  c.regions = static_cast<int>(regions.size());
  c.regions_covered = static_cast<int>(std::count_if(regions.begin(), regions.end(),
                                                     [&](int n) { return n >= o.min_corners_per_region; }));
  c.covered_fraction = static_cast<double>(c.regions_covered) / c.regions;
  for (int b = 0; b < 4; ++b) c.border_share[b] = c.corners ? static_cast<double>(border[b]) / c.corners : 0;
  c.distance_histogram = MakeHistogram(c.distance_m, 0.1);
  c.angle_histogram = MakeHistogram(c.view_angle_deg, 5.0);

  // Hints. The thresholds are rules of thumb for a calibration recording, stated in the text.
  char buf[256];
  if (c.frames_with_target < 100) {
    std::snprintf(buf, sizeof buf, "only %d frames show the target; record longer (a minute or more at 20 Hz)",
                  c.frames_with_target);
    c.hints.push_back(buf);
  }
  static const char* sides[4] = {"left", "right", "top", "bottom"};
  for (int b = 0; b < 4; ++b)
    if (c.corners > 0 && c.border_share[b] < 0.02) {
      std::snprintf(buf, sizeof buf,
                    "the corners rarely reach the %s %.0f %% of the image (%.1f %% of them): the lens distortion "
                    "there is poorly constrained; move the target into that edge",
                    sides[b], 100 * o.border_fraction, 100 * c.border_share[b]);
      c.hints.push_back(buf);
    }
  if (!c.view_angle_deg.empty()) {
    const double a90 = Quantile(c.view_angle_deg, 0.9);
    if (a90 < 20) {
      std::snprintf(buf, sizeof buf,
                    "the target was seen nearly face-on (90 %% of frames within %.0f deg): tilt it more (30-50 deg) "
                    "so that focal length and distance separate",
                    a90);
      c.hints.push_back(buf);
    }
    const double d10 = Quantile(c.distance_m, 0.1), d90 = Quantile(c.distance_m, 0.9);
    if (d90 < 1.25 * d10) {
      std::snprintf(buf, sizeof buf, "the distance varied little (%.2f-%.2f m for 80 %% of frames): vary it", d10, d90);
      c.hints.push_back(buf);
    }
  }
  return c;
}

void WriteCoverageJson(JsonWriter& w, const CameraCoverage& c) {
  w.BeginObject();
  w.Key("camera").Value(c.camera);
  w.Key("resolution").BeginArray().Value(c.width).Value(c.height).EndArray();
  w.Key("frames").Value(c.frames);
  w.Key("frames_with_target").Value(c.frames_with_target);
  w.Key("frames_with_pose").Value(c.frames_with_pose);
  w.Key("corners").Value(static_cast<double>(c.corners));
  w.Key("regions").Value(c.regions);
  w.Key("regions_covered").Value(c.regions_covered);
  w.Key("covered_fraction").Value(c.covered_fraction);
  w.Key("border_share").BeginObject();
  static const char* sides[4] = {"left", "right", "top", "bottom"};
  for (int b = 0; b < 4; ++b) w.Key(sides[b]).Value(c.border_share[b]);
  w.EndObject();
  auto hist = [&](const char* key, const Histogram& h) {
    w.Key(key).BeginObject();
    w.Key("lo").Value(h.lo);
    w.Key("step").Value(h.step);
    w.Key("counts").BeginArray();
    for (int n : h.counts) w.Value(n);
    w.EndArray();
    w.EndObject();
  };
  hist("distance_m", c.distance_histogram);
  hist("view_angle_deg", c.angle_histogram);
  w.Key("heat_map").BeginObject();
  w.Key("cell_px").Value(c.heat_cell_px);
  w.Key("cols").Value(c.heat_cols);
  w.Key("rows").Value(c.heat_rows);
  w.Key("corners").BeginArray();
  for (int n : c.heat) w.Value(n);
  w.EndArray();
  w.EndObject();
  w.Key("hints").BeginArray();
  for (const auto& h : c.hints) w.Value(h);
  w.EndArray();
  w.EndObject();
}

std::string FormatCoverage(const CameraCoverage& c) {
  std::ostringstream os;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: target in %d of %d frames, %ld corners; %d of %d image regions covered (%.0f %%)\n",
                c.camera.c_str(), c.frames_with_target, c.frames, c.corners, c.regions_covered, c.regions,
                100 * c.covered_fraction);
  os << buf;
  std::snprintf(buf, sizeof buf, "  corners in the border bands: left %.1f %%, right %.1f %%, top %.1f %%, bottom %.1f %%\n",
                100 * c.border_share[0], 100 * c.border_share[1], 100 * c.border_share[2], 100 * c.border_share[3]);
  os << buf;
  if (!c.distance_m.empty()) {
    std::snprintf(buf, sizeof buf,
                  "  distance %.2f / %.2f / %.2f m, viewing angle %.0f / %.0f / %.0f deg (10 %% / median / 90 %%, %d frames "
                  "with a pose)\n",
                  Quantile(c.distance_m, 0.1), Quantile(c.distance_m, 0.5), Quantile(c.distance_m, 0.9),
                  Quantile(c.view_angle_deg, 0.1), Quantile(c.view_angle_deg, 0.5), Quantile(c.view_angle_deg, 0.9),
                  c.frames_with_pose);
    os << buf;
  }
  for (const auto& h : c.hints) os << "  hint: " << h << "\n";
  return os.str();
}

std::vector<Plot> CoveragePlots(const CameraCoverage& c) {
  std::vector<Plot> plots;
  if (c.heat_cols > 0 && c.heat_rows > 0) {
    CornerHeatMap m;
    m.camera = c.camera;
    m.width = c.width, m.height = c.height;
    m.cell_px = c.heat_cell_px, m.cols = c.heat_cols, m.rows = c.heat_rows;
    m.counts = c.heat;
    char caption[300];
    std::snprintf(caption, sizeof caption,
                  "Detected corners per %d x %d px cell over the image (grey: none). %d of %d regions of the "
                  "coverage grid hold enough corners (%.0f %%); the border bands hold left %.1f %%, right %.1f %%, "
                  "top %.1f %%, bottom %.1f %% of them.",
                  c.heat_cell_px, c.heat_cell_px, c.regions_covered, c.regions, 100 * c.covered_fraction,
                  100 * c.border_share[0], 100 * c.border_share[1], 100 * c.border_share[2], 100 * c.border_share[3]);
    plots.push_back(CornerHeatMapPlot(m, caption));
  }
  auto histogram = [&](const Histogram& hist, const std::string& name, const std::string& what, const std::string& unit) {
    PlotSeries s;
    s.style = SeriesStyle::kSteps;
    s.label = "frames";
    for (size_t b = 0; b < hist.counts.size(); ++b) {
      s.x.push_back(hist.lo + b * hist.step);
      s.y.push_back(hist.counts[b]);
      s.x.push_back(hist.lo + (b + 1) * hist.step);
      s.y.push_back(hist.counts[b]);
    }
    PlotOptions o{c.camera + ": " + what + " of the target", what + " [" + unit + "]", "frames"};
    o.height = 260;
    plots.push_back({c.camera + "-" + name, {s}, o,
                     "Frames per bin of " + what + " (camera centre to target centre; angle between the optical "
                     "axis and the target's normal), from each frame's own PnP pose: a calibration recording "
                     "should span distances and tilt the target by 30-50 deg. " +
                         std::to_string(c.frames_with_pose) + " of " + std::to_string(c.frames_with_target) +
                         " frames with the target had a pose.", std::nullopt});
  };
  if (!c.distance_histogram.counts.empty()) histogram(c.distance_histogram, "distance", "distance", "m");
  if (!c.angle_histogram.counts.empty()) histogram(c.angle_histogram, "view-angle", "view angle", "deg");
  return plots;
}

}  // namespace vical

#pragma once
// Coverage of a camera's detections: what a user needs to decide whether to record again. Where in
// the image the corners fell (a heat map, and the share of the image they reached), how far the
// target was and at which angle it was seen (per-frame PnP poses), with hints where the recording
// constrains something poorly (image borders never reached: distortion; little tilt: focal length
// and the camera-IMU rotation about the optical axis; one distance only).
#include <string>
#include <vector>

#include "core/data/dataset.h"

namespace vical {

struct CoverageOptions {
  int heat_cell_px = 16;       // heat-map cell size
  int coverage_cols = 8;       // the image is divided into coverage_cols x coverage_rows regions;
  int coverage_rows = 6;       // "covered" counts those with at least min_corners_per_region corners
  int min_corners_per_region = 20;
  double border_fraction = 0.15;  // width of the border bands checked for corners
  double max_pnp_rms_px = 5.0;    // frames whose PnP fits worse get no distance and angle
  void Check() const;
};

// Where a camera's corners fell: detected corners per heat_cell_px square cell of the image, added
// frame by frame. The heat map of coverage.json (AnalyzeCoverage fills one) and the one live ingest
// shows filling as frames arrive are this same count.
struct CornerHeatMap {
  std::string camera;
  int width = 0, height = 0;
  int cell_px = 16, cols = 0, rows = 0;
  std::vector<int> counts;  // row-major, rows x cols
  long corners = 0;         // inside the image (those outside are not counted)
  int frames = 0, frames_with_target = 0;

  CornerHeatMap() = default;
  CornerHeatMap(std::string camera, int width, int height, int cell_px);  // throws on sizes < 1
  // Counts the frame's corners. A corner's cell is that of its pixel (pixel centres at integers).
  void Add(const CameraFrame& frame);
};

// The heat map as a plot (cells without corners grey), with `caption`.
struct Plot;
Plot CornerHeatMapPlot(const CornerHeatMap& map, const std::string& caption);

struct Histogram {
  double lo = 0, step = 1;
  std::vector<int> counts;
};

struct CameraCoverage {
  std::string camera;
  int width = 0, height = 0;
  int frames = 0, frames_with_target = 0, frames_with_pose = 0;
  long corners = 0;
  int heat_cell_px = 16, heat_cols = 0, heat_rows = 0;
  std::vector<int> heat;             // corners per cell, row-major (heat_rows x heat_cols)
  int regions_covered = 0, regions = 0;
  double covered_fraction = 0;       // regions_covered / regions
  // Corners in each border band (left, right, top, bottom): share of all corners.
  double border_share[4] = {0, 0, 0, 0};
  std::vector<double> distance_m;    // per frame with a pose: camera centre to target centre
  std::vector<double> view_angle_deg;  // angle between the optical axis and the target's normal
  Histogram distance_histogram, angle_histogram;
  std::vector<std::string> hints;
};

// `known`: frame poses already estimated by the same PnP (the initialiser's, InitialEstimate::
// frame_poses), used instead of solving again for those frames; the others are solved here.
struct FramePose;
CameraCoverage AnalyzeCoverage(const CameraStream& camera, const Target& target, const CoverageOptions& options = {},
                               const std::vector<FramePose>* known = nullptr);

// The coverage as plots: the heat map of corners over the image, the histograms of distance and
// view angle.
std::vector<Plot> CoveragePlots(const CameraCoverage& coverage);

// JSON object (for coverage.json) and a text summary.
class JsonWriter;
void WriteCoverageJson(JsonWriter& w, const CameraCoverage& coverage);
std::string FormatCoverage(const CameraCoverage& coverage);

}  // namespace vical

#pragma once
// The frame ledger of a calibration: every frame of the reference camera with the target, whether
// the fit used it and, where not, why; its reprojection error; the fitted IMU pose at its time; and
// each corner's measured position and residual. Written beside results.json as frames.json and
// corner-residuals.csv; the workbench's frames panel and 3D view read them.
#include <cmath>
#include <string>
#include <vector>

#include "core/geometry/pose.h"

namespace vical {

struct FrameRecord {
  int64_t t_ns = 0;  // camera clock
  int corners = 0;   // detected
  bool used = false;
  std::string reason;                 // why it was not used; "" when used
  double reprojection_px_rms = NAN;   // of its corners' residuals, used frames
  // The fitted IMU pose T_target_imu at the frame's IMU time t_ns + timeshift_cam_imu (mid-frame;
  // time drift and rolling shutter aside), where the trajectory covers it.
  bool has_pose = false;
  Pose T_target_imu;
};

// One corner of a used frame: measured (u, v) and residual (predicted - measured) [px].
struct CornerResidual {
  int64_t t_ns = 0;
  int point_id = 0;
  double u = 0, v = 0, du = 0, dv = 0;
};

struct FrameLedger {
  std::string camera;
  double sigma_px = NAN;  // the corner noise the fit weighted with
  int images = 0, images_without_target = 0;  // from the detection pass, where the data had images
  std::vector<FrameRecord> frames;            // in time order
  std::vector<CornerResidual> corners;        // of the used frames, in time order
};

// MakeFrameLedger (a fit's ledger) is in fit_plots.h.

// frames.json (without the corners) and corner-residuals.csv into `dir`, each written atomically.
void WriteFrameLedger(const FrameLedger& ledger, const std::string& dir);
// Reads frames.json of `dir`; with `with_corners`, corner-residuals.csv too. Throws vical::Error
// naming the file and the key or line.
FrameLedger ReadFrameLedger(const std::string& dir, bool with_corners = false);

}  // namespace vical

#pragma once
// Screening of a loaded recording for stretches that must not enter the estimate as they are:
//  - the rig at rest for long: gyroscope and accelerometer within their noise (imu.yaml) over
//    every half second and, where a camera sees the target, its corners still; such a stretch
//    carries no information on the calibration but costs spline knots, so its inside is left
//    out (the static data at its ends, which bind gravity and the biases, is kept);
//  - the target out of a camera's view for long: the trajectory there would rest on the IMU
//    alone (dead reckoning from a start that the initialisation only interpolated), so that
//    camera's calibration leaves out the IMU samples between the frames on either side;
//  - the IMU at its range limit: clipped samples are wrong measurements; they and a margin around
//    them (the sensor's own filter smears the clipping) are left out. The limit is the profile's,
//    else imu.yaml's (vical's keys gyroscope_range, accelerometer_range), else found in the
//    data (runs of samples stuck at an axis' extreme value).
// Each stretch becomes a DataExclusion (IMU clock) and a note naming it with its time range in
// seconds from the first IMU sample (the clock of data.time_window). CalibrationProblem builds no
// factor inside an exclusion and holds the spline knots that are then without a measurement, so
// the parts on either side are estimated with one set of calibration parameters.
#include "core/data/dataset.h"

namespace vical {

struct ScreeningOptions {
  bool enabled = true;
  double block_s = 0.5;             // rest is judged per block of this length
  double quiet_sigmas = 4;          // a block is quiet when every axis' spread is within this many
                                    // sigmas of imu.yaml's white noise (density x sqrt(rate))
  double still_px = 2;              // ... and the target's corners moved less than this over it (median)
  double min_rest_s = 5;            // rests at least this long are left out ...
  double rest_keep_s = 1;           // ... except this much at each end
  double max_target_gap_s = 2;      // a camera without the target for longer: the IMU between is left out ...
  double gap_keep_s = 0.25;         // ... except this much next to the frames on either side
  int min_corners = 6;              // a frame with fewer corners does not count as seeing the target
  double gyroscope_range = 0;       // [rad/s] 0: imu.yaml's, else found in the data
  double accelerometer_range = 0;   // [m/s^2] likewise
  double saturation_fraction = 0.99;  // |value| >= this x range counts as clipped
  double saturation_margin_s = 0.02;  // left out either side of clipped samples
  void Check() const;
};

// Appends the stretches found to dataset->exclusions (in time order) and one note per rest, gap
// and saturated sensor to dataset->notes. Nothing when !options.enabled.
void ScreenDataset(const ScreeningOptions& options, Dataset* dataset);

}  // namespace vical

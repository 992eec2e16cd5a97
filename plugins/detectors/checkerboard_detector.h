#pragma once
// Checkerboard detection and video-rate tracking. Ids follow ../shared/formats.md (id = row * cols +
// col), with the printed side seen from the target's +z side as for the AprilGrid.
//
// Full detection: OpenCV's classic quad detector (findChessboardCorners without adaptive threshold,
// about 4 ms on a 752x480 image), and the sector-based detector (findChessboardCornersSB, at half
// resolution on images of 640 px and wider) only where the classic one finds nothing or its
// corners fail the checks. Every board found, detected or tracked, goes through the same steps:
//  - order: rows of `cols` corners with the target's handedness (the signed area of all cells);
//  - grid check: along rows and columns neighbouring spacings change smoothly (a corner lost to a
//    neighbour, a row wrapped into the next, or a transposed listing break this);
//  - sub-pixel refinement: cornerSubPix with a wide window pulls the corners in, then each moves to
//    the point about which the image is most nearly half-turn symmetric (unbiased by symmetric
//    blur), and must come back there when refined again from 1.2 px away;
//  - orientation and verification from the colours of all (rows + 1) x (cols + 1) squares, the
//    outer ring included: each pair of adjacent squares must have the darker one where the board's
//    colouring puts it (square (-1, -1), diagonally outside corner 0, is black). With rows + cols
//    odd a half turn swaps the colouring, so the sign of the pairs' median contrast decides the
//    order, and every pair inside the image must agree with it by a clear margin — an occluded,
//    shifted or half-detected board fails. Boards with rows + cols even look the same after a half
//    turn and are refused; boards with rows != cols can never be taken for a quarter turn, since
//    rows of `cols` corners are their own shape.
// Tracking (CreateTracker) predicts each frame's corners from the previous two at constant image
// velocity, refines them as above and runs the same checks (ids are carried over, so the
// orientation must not change: a board moved by exactly one square fails the colours). Where that
// fails, where the previous accepted frame is older than `max_track_gap_s`, and every
// `full_detection_every` frames, the frame is detected in full; a full detection whose corners lie
// nearer the previous frame's corners after a half turn than as they are is rejected.
#include <memory>

#include "core/sensors/detector.h"
#include "plugins/targets/grid_targets.h"

namespace vical {

struct CheckerboardDetectorOptions {
  int full_detection_every = 10;   // tracked frames between full detections
  double max_track_gap_s = 0.25;   // a previous frame older than this is not followed
  double min_contrast = 8.0;       // grey levels between adjacent squares (median), and a quarter of
                                   // it for every pair
  bool exhaustive = false;         // CALIB_CB_EXHAUSTIVE for the sector detector (slow, about 0.6 s)
  void Check() const;
};

class CheckerboardDetector final : public TargetDetector {
 public:
  // Throws vical::Error for a board whose ids are ambiguous (rows + cols even).
  explicit CheckerboardDetector(std::shared_ptr<const CheckerboardTarget> target,
                                const CheckerboardDetectorOptions& options = {});
  TargetDetection Detect(const ImageView& image) const override;
  std::string Describe() const override;
  std::unique_ptr<DetectionTracker> CreateTracker() const override;

  const CheckerboardTarget& target() const { return *target_; }
  const CheckerboardDetectorOptions& options() const { return options_; }

 private:
  std::shared_ptr<const CheckerboardTarget> target_;
  CheckerboardDetectorOptions options_;
};

}  // namespace vical

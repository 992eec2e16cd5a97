#pragma once
// Target detection: the point ids of ../shared/formats.md and their sub-pixel image positions in
// one image. Detectors are plugins keyed by the target's name; Detect() may be called from several
// threads at once.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/sensors/image.h"

namespace vical {

struct TargetDetection {
  std::vector<int> ids;             // point ids, ascending
  std::vector<Eigen::Vector2d> uv;  // image positions [px], pixel centres at integer coordinates
  int elements_found = 0;           // tags (aprilgrid) or boards (checkerboard) seen, before checks
  int elements_rejected = 0;        // of those, rejected (ids not in the grid, duplicates)
  int max_foreign_id = -1;          // largest tag id seen that is not in the grid (-1: none)
  bool layout_mismatch = false;     // the elements seen do not lie where the target puts them
  bool accepted = false;            // enough of the target for the frame to be used
  bool tracked = false;             // found by following the previous frames (DetectionTracker)
  std::string reason;               // why the frame was not accepted, or what was rejected
};

// Video-rate detection: follows the target through consecutive images of one camera, predicting
// each frame's corners from the previous frames, and detects it afresh where the track is lost.
// Next() gets the images in time order; a tracker is used by one thread at a time. A tracked
// frame passes the same checks as a detected one.
class DetectionTracker {
 public:
  virtual ~DetectionTracker() = default;
  virtual TargetDetection Next(const ImageView& image, int64_t t_ns) = 0;
};

class TargetDetector {
 public:
  virtual ~TargetDetector() = default;
  // Throws vical::Error for an image it cannot take (unsupported channels or depth).
  virtual TargetDetection Detect(const ImageView& image) const = 0;
  // Name, version and settings: what the detections depend on besides the image (cache keys).
  virtual std::string Describe() const = 0;
  // A tracker over consecutive images, or nullptr where the detector has none (every image is then
  // detected on its own). The tracker may outlive the detector.
  virtual std::unique_ptr<DetectionTracker> CreateTracker() const { return nullptr; }
};

}  // namespace vical

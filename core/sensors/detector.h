#pragma once
// Target detection: the point ids of ../shared/formats.md and their sub-pixel image positions in
// one image. Detectors are plugins keyed by the target's name; Detect() may be called from several
// threads at once.
#include <Eigen/Core>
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
  std::string reason;               // why the frame was not accepted, or what was rejected
};

class TargetDetector {
 public:
  virtual ~TargetDetector() = default;
  // Throws vical::Error for an image it cannot take (unsupported channels or depth).
  virtual TargetDetection Detect(const ImageView& image) const = 0;
  // Name, version and settings: what the detections depend on besides the image (cache keys).
  virtual std::string Describe() const = 0;
};

}  // namespace vical

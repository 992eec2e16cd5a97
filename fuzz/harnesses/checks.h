#pragma once
// What a detection must satisfy whatever the image: the corners accepted are points of the target,
// ascending and unique, at finite positions within (half a pixel around) the image.
#include "core/sensors/target.h"
#include "fuzz/harness.h"
#include "plugins/data_sources/image_stream.h"

namespace vical::fuzz {

inline void CheckDetection(const ImageDetection& r, const Target& target, int width, int height) {
  const TargetDetection& d = r.detection;
  if (d.ids.size() != d.uv.size()) Defect("a detection has different numbers of ids and positions");
  if (!d.accepted && !r.frame.corners.empty()) Defect("corners of a frame that was not accepted were kept");
  for (size_t k = 0; k < d.ids.size(); ++k) {
    if (k > 0 && d.ids[k] <= d.ids[k - 1]) Defect("detected ids not ascending and unique");
    if (!target.HasPoint(d.ids[k])) Defect("a detected id is not a point of the target");
    const Eigen::Vector2d& uv = d.uv[k];
    if (!uv.allFinite() || uv.x() < -0.5 || uv.y() < -0.5 || uv.x() > width - 0.5 || uv.y() > height - 0.5)
      Defect("a detected corner lies outside the image");
  }
}

}  // namespace vical::fuzz

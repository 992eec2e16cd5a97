#pragma once
// Checkerboard detection with OpenCV's sector-based detector (findChessboardCornersSB; the classic
// findChessboardCorners where it fails) and sub-pixel refinement. Ids follow ../shared/formats.md
// (id = row * cols + col), with the printed side seen from the target's +z side as for the AprilGrid.
// A board with rows + cols odd looks different after a half turn, so its orientation is fixed by the
// colour of the square diagonally outside corner 0 (dark); a board with rows + cols even is
// symmetric under a half turn, its ids would be ambiguous, and the detector refuses it.
#include <memory>

#include "core/sensors/detector.h"
#include "plugins/targets/grid_targets.h"

namespace vical {

class CheckerboardDetector final : public TargetDetector {
 public:
  // Throws vical::Error for a board whose ids are ambiguous (rows + cols even).
  explicit CheckerboardDetector(std::shared_ptr<const CheckerboardTarget> target);
  TargetDetection Detect(const ImageView& image) const override;
  std::string Describe() const override;

 private:
  std::shared_ptr<const CheckerboardTarget> target_;
};

}  // namespace vical

#pragma once
// An output of the detection pass of `vical detect` besides the detections and the coverage
// report: overlays of the detected corners, a video of them, a coverage heat map. A plugin
// registers it with the command-line options that ask for it (registry.h,
// PluginRegistry::AddDetectionOutput); `vical detect` offers those options, creates the outputs
// they ask for and feeds them every decoded image.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/data/dataset.h"
#include "core/diagnostics/coverage.h"
#include "core/sensors/detector.h"
#include "core/sensors/image.h"
#include "core/util/progress.h"

namespace vical {

class DetectionOutput {
 public:
  virtual ~DetectionOutput() = default;
  // False for an output that writes from the dataset alone: the pass then skips OnImage for it.
  virtual bool WantsImages() const { return true; }
  // Every decoded image with what the detector found in it; from the detection worker threads in
  // no particular order, so implementations must be thread-safe. `index` is the image's place in
  // its camera's stream. An exception marks that image unusable (named in the detection report).
  virtual void OnImage(const std::string& camera, size_t index, int64_t t_ns, const ImageView& image,
                       const TargetDetection& detection) = 0;
  // After the pass, with the loaded dataset and each camera's coverage (in dataset.cameras' order,
  // as the command analysed it for coverage.json): writes what is left to write and returns what
  // was written, for the command's closing line ("overlays/<camera>/"); problems go to `warn`.
  virtual std::string Finish(const Dataset& dataset, const std::vector<CameraCoverage>& coverage,
                             const WarningCallback& warn) = 0;
};

}  // namespace vical

#pragma once
// The built-in outputs of `vical detect` (core/diagnostics/detection_output.h): the coverage heat map of
// every camera, always written, and the overlays of the detected corners (--overlays N: every N-th
// image) with their video (--video).
#include "core/pipeline/registry.h"

namespace vical {
void RegisterDetectionOutputs(PluginRegistry* registry);
}  // namespace vical

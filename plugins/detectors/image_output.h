#pragma once
// Images written for a user checking the detection: an overlay of the detected corners with their
// ids on the image, and the coverage heat map. PNG files (OpenCV's encoder).
#include <string>
#include <vector>

#include "core/diagnostics/coverage.h"
#include "core/sensors/detector.h"
#include "core/sensors/image.h"

namespace vical {

// The image (as 8-bit colour) with each detected corner circled and numbered; green when the frame
// was accepted, red otherwise, with the detector's reason written at the top.
void WriteDetectionOverlay(const std::string& path, const ImageView& image, const TargetDetection& detection);

// The corners-per-cell map of `coverage`, scaled to the image size, in a perceptual colour map
// (black: no corner), with the region grid used for the covered fraction drawn over it.
void WriteCoverageHeatMap(const std::string& path, const CameraCoverage& coverage, const CoverageOptions& options = {});

// Joins PNG files (in the given order) into an MJPEG AVI video at `fps` (MjpegAviWriter); frames
// of another size than the first, or that cannot be read, are left out. Returns "" or why no video
// was written.
std::string WriteVideo(const std::string& path, const std::vector<std::string>& png_files, double fps);

}  // namespace vical

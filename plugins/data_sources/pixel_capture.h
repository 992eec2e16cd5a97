#pragma once
// The pixels the direct camera error keeps of an image (PixelCaptureOptions, core/data/data_source.h;
// 2017 paper eq. 24), chosen in the detection pass while the image is decoded: nothing else of the
// image outlives the pass.
#include <opencv2/core.hpp>
#include <vector>

#include "core/data/data_source.h"

namespace vical {

// The pixels of the grey image `grey` (8 or 16 bit, one channel) to keep for a frame whose detected
// corners are `frame.corners`: none where fewer than 4 corners were found; about
// options.max_pixels at most (an evenly spread subset where more pass). Pixels at or above
// options.saturation are not kept; `saturated`, if given, gets how many of the selected ones were.
std::vector<FramePixel> CapturePixels(const cv::Mat& grey, const CameraFrame& frame, const PixelCaptureOptions& options,
                                      long* saturated = nullptr);

}  // namespace vical

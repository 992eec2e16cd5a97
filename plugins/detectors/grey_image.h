#pragma once
// Conversion of any ImageView to the 8-bit grey image the detectors work on.
#include <opencv2/core.hpp>

#include "core/sensors/image.h"

namespace vical {

// A view of an OpenCV image (8 or 16 bits, any channel count; checked where it is used).
ImageView ViewOf(const cv::Mat& image);

// 8-bit grey copy of `image`. Colour is converted with the usual luma weights; 16-bit grey is
// scaled so that its 0.1 % and 99.9 % percentiles span 0..255 (16-bit sensors rarely use the full
// range). Throws vical::Error for other channel counts or depths.
cv::Mat ToGrey8(const ImageView& image);

}  // namespace vical

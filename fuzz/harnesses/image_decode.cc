// Harness for vical's image codec (core/io/image_codec.h): bytes decoded in every mode. A decode
// either refuses with a reason or gives an image of a layout the codec documents, which encodes
// to PNG and decodes back to the same pixels.
#include <cstdlib>
#include <cstdio>

#include "core/io/image_codec.h"
#include "fuzz/harness.h"

namespace vical::fuzz {

void ImageDecode(const uint8_t* data, size_t size) {
  for (ImageMode mode : {ImageMode::kUnchanged, ImageMode::kGrey8, ImageMode::kColour8}) {
    std::string problem;
    const cv::Mat m = DecodeImageBytes(data, size, mode, &problem);
    if (m.empty()) {
      if (problem.empty()) {
        std::fprintf(stderr, "an empty image without a reason\n");
        std::abort();
      }
      continue;
    }
    const int c = m.channels();
    const bool layout_ok = (m.depth() == CV_8U || m.depth() == CV_16U) && (c == 1 || c == 3 || c == 4) &&
                           (mode != ImageMode::kGrey8 || m.type() == CV_8UC1) &&
                           (mode != ImageMode::kColour8 || m.type() == CV_8UC3);
    if (!layout_ok || !problem.empty()) {
      std::fprintf(stderr, "decoded type %d in mode %d with problem '%s'\n", m.type(), static_cast<int>(mode), problem.c_str());
      std::abort();
    }
    const cv::Mat back = DecodeImageBytes(EncodePng(m), ImageMode::kUnchanged, &problem);
    if (back.size() != m.size() || back.type() != m.type() || cv::norm(back, m, cv::NORM_INF) != 0) {
      std::fprintf(stderr, "the PNG of a decoded image decodes differently\n");
      std::abort();
    }
  }
}

}  // namespace vical::fuzz

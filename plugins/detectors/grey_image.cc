#include "plugins/detectors/grey_image.h"

#include <opencv2/imgproc.hpp>

#include "core/util/error.h"

namespace vical {

ImageView ViewOf(const cv::Mat& m) {
  ImageView v;
  v.width = m.cols;
  v.height = m.rows;
  v.channels = m.channels();
  v.bytes_per_channel = static_cast<int>(m.elemSize1());
  v.stride = m.step[0];
  v.data = m.data;
  return v;
}

cv::Mat ToGrey8(const ImageView& im) {
  if (!im.data || im.width <= 0 || im.height <= 0) VICAL_THROW("empty image");
  if (im.bytes_per_channel != 1 && im.bytes_per_channel != 2)
    VICAL_THROW("unsupported image depth: " << 8 * im.bytes_per_channel << " bits per channel (8 or 16)");
  if (im.channels != 1 && im.channels != 3 && im.channels != 4)
    VICAL_THROW("unsupported image: " << im.channels << " channels (1, 3 or 4)");
  const int depth = im.bytes_per_channel == 1 ? CV_8U : CV_16U;
  const cv::Mat src(im.height, im.width, CV_MAKETYPE(depth, im.channels), const_cast<uint8_t*>(im.data), im.stride);
  cv::Mat grey;
  if (im.channels == 1) grey = src;
  else cv::cvtColor(src, grey, im.channels == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
  if (depth == CV_8U) return grey.clone();
  // 16 bits: percentile stretch.
  std::vector<int> hist(65536, 0);
  for (int r = 0; r < grey.rows; ++r) {
    const uint16_t* p = grey.ptr<uint16_t>(r);
    for (int c = 0; c < grey.cols; ++c) ++hist[p[c]];
  }
  const long n = static_cast<long>(grey.rows) * grey.cols;
  long acc = 0;
  int lo = 0, hi = 65535;
  for (int v = 0; v < 65536; ++v) {
    acc += hist[v];
    if (acc <= n / 1000) lo = v;
    if (acc < n - n / 1000) hi = v + 1;
  }
  if (hi <= lo) hi = lo + 1;
  cv::Mat out;
  grey.convertTo(out, CV_8U, 255.0 / (hi - lo), -255.0 * lo / (hi - lo));
  return out;
}

}  // namespace vical

#include "plugins/data_sources/pixel_capture.h"

#include <opencv2/imgproc.hpp>

#include "core/util/error.h"

namespace vical {

std::vector<FramePixel> CapturePixels(const cv::Mat& grey, const CameraFrame& frame, const PixelCaptureOptions& o,
                                      long* saturated_count) {
  std::vector<FramePixel> out;
  if (saturated_count) *saturated_count = 0;
  if (frame.corners.size() < 4 || grey.empty()) return out;
  VICAL_CHECK(grey.channels() == 1 && (grey.depth() == CV_8U || grey.depth() == CV_16U));
  const double scale = grey.depth() == CV_16U ? 257.0 : 1.0;  // thresholds are given for 8 bits
  cv::Mat image;
  grey.convertTo(image, CV_32F);
  // The region: the detected corners' hull, widened about its centre (the board's printed border
  // lies outside its outermost corners).
  std::vector<cv::Point2f> points;
  for (const CornerObservation& c : frame.corners) points.emplace_back(static_cast<float>(c.uv.x()), static_cast<float>(c.uv.y()));
  std::vector<cv::Point2f> hull;
  cv::convexHull(points, hull);
  cv::Point2f centre(0, 0);
  for (const auto& p : hull) centre += p;
  centre *= 1.0f / static_cast<float>(hull.size());
  std::vector<cv::Point> region;
  for (const auto& p : hull) region.emplace_back(cv::Point(cvRound(centre.x + (p.x - centre.x) * (1 + o.hull_growth)),
                                                           cvRound(centre.y + (p.y - centre.y) * (1 + o.hull_growth))));
  cv::Mat mask = cv::Mat::zeros(image.size(), CV_8U);
  cv::fillConvexPoly(mask, region, cv::Scalar(255));
  // Central-difference gradient magnitude above tau, then grown by the margin.
  cv::Mat gx, gy, magnitude;
  cv::Sobel(image, gx, CV_32F, 1, 0, 1, 0.5);  // (right - left) / 2
  cv::Sobel(image, gy, CV_32F, 0, 1, 1, 0.5);
  cv::magnitude(gx, gy, magnitude);
  cv::Mat selected = (magnitude > o.gradient_threshold * scale) & mask;
  if (o.margin_px > 0)
    cv::dilate(selected, selected, cv::getStructuringElement(cv::MORPH_RECT, {2 * o.margin_px + 1, 2 * o.margin_px + 1}));
  selected &= mask;
  const float saturated = static_cast<float>(o.saturation * scale);
  for (int v = 1; v + 1 < image.rows; ++v) {
    const uint8_t* s = selected.ptr<uint8_t>(v);
    const float* level = image.ptr<float>(v);
    for (int u = 1; u + 1 < image.cols; ++u) {
      if (!s[u]) continue;
      if (level[u] >= saturated) {
        if (saturated_count) ++*saturated_count;
        continue;
      }
      out.push_back({static_cast<uint16_t>(u), static_cast<uint16_t>(v), static_cast<float>(level[u] / scale)});
    }
  }
  if (static_cast<int>(out.size()) > o.max_pixels) {
    // Every k-th pixel of a diagonal lattice (u + 3 v mod k): spread over every edge, in every
    // direction, rather than every k-th of the scan (which would keep whole rows).
    const int k = static_cast<int>((out.size() + o.max_pixels - 1) / o.max_pixels);
    std::vector<FramePixel> kept;
    kept.reserve(o.max_pixels + o.max_pixels / 4);
    for (const FramePixel& p : out)
      if ((p.u + 3 * p.v) % k == 0) kept.push_back(p);
    out.swap(kept);
  }
  return out;
}

}  // namespace vical

#include "plugins/detectors/checkerboard_detector.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/util/error.h"
#include "plugins/detectors/grey_image.h"

namespace vical {

CheckerboardDetector::CheckerboardDetector(std::shared_ptr<const CheckerboardTarget> target)
    : target_(std::move(target)) {
  VICAL_CHECK(target_);
  if ((target_->point_rows() + target_->point_cols()) % 2 == 0)
    VICAL_THROW("checkerboard " << target_->point_rows() << "x" << target_->point_cols()
                                << " (targetRows x targetCols inner corners) looks the same after a half turn, so "
                                   "its point ids are ambiguous; use a board with targetRows + targetCols odd");
}

TargetDetection CheckerboardDetector::Detect(const ImageView& image) const {
  const cv::Mat grey = ToGrey8(image);
  const int rows = target_->point_rows(), cols = target_->point_cols();
  std::vector<cv::Point2f> corners;
  TargetDetection out;
  bool found = cv::findChessboardCornersSB(grey, cv::Size(cols, rows), corners,
                                           cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  // The classic quad-based detector finds some strongly tilted boards the sector-based one misses.
  if (!found)
    found = cv::findChessboardCorners(grey, cv::Size(cols, rows), corners,
                                      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!found || static_cast<int>(corners.size()) != rows * cols) {
    out.reason = "no " + std::to_string(rows) + "x" + std::to_string(cols) + " board found";
    return out;
  }
  out.elements_found = 1;
  cv::cornerSubPix(grey, corners, cv::Size(3, 3), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
  // Orientation: the square diagonally outside corner 0 is dark. It is the square centred at
  // p0 - (p1 - p0) / 2 - (pc - p0) / 2 (p1 the next corner in the row, pc the next row's first).
  auto sample = [&](const cv::Point2f& p) {
    const int x = cvRound(p.x), y = cvRound(p.y);
    if (x < 0 || y < 0 || x >= grey.cols || y >= grey.rows) return -1.0;
    return static_cast<double>(grey.at<uint8_t>(y, x));
  };
  const cv::Point2f p0 = corners[0], p1 = corners[1], pc = corners[cols];
  const cv::Point2f outside = p0 - 0.5f * (p1 - p0) - 0.5f * (pc - p0);
  const cv::Point2f inside = p0 + 0.5f * (p1 - p0) + 0.5f * (pc - p0);
  const double v_out = sample(outside), v_in = sample(inside);
  // The inside square at corner 0 has the opposite colour: compare the two (the outside one may
  // fall off the image, then the inside one alone decides).
  const bool flip = v_out >= 0 ? v_out > v_in : v_in < 128;
  if (flip) std::reverse(corners.begin(), corners.end());
  for (int i = 0; i < rows * cols; ++i) {
    out.ids.push_back(i);
    out.uv.emplace_back(corners[i].x, corners[i].y);
  }
  out.accepted = true;
  return out;
}

}  // namespace vical

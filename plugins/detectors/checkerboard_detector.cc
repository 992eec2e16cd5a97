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

std::string CheckerboardDetector::Describe() const {
  return "checkerboard detector 1 (findChessboardCornersSB, classic fallback, cornerSubPix)";
}

TargetDetection CheckerboardDetector::Detect(const ImageView& image) const {
  const cv::Mat grey = ToGrey8(image);
  const int rows = target_->point_rows(), cols = target_->point_cols();
  std::vector<cv::Point2f> corners;
  TargetDetection out;
  // The sector-based detector refines its corners itself (CALIB_CB_ACCURACY); the classic quad-based
  // one, which finds some strongly tilted boards the other misses, needs cornerSubPix.
  bool found = cv::findChessboardCornersSB(grey, cv::Size(cols, rows), corners,
                                           cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
  bool refine = false;
  if (!found) {
    found = cv::findChessboardCorners(grey, cv::Size(cols, rows), corners,
                                      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    refine = true;
  }
  if (!found || static_cast<int>(corners.size()) != rows * cols) {
    out.reason = "no " + std::to_string(rows) + "x" + std::to_string(cols) + " board found";
    return out;
  }
  out.elements_found = 1;
  if (refine)
    cv::cornerSubPix(grey, corners, cv::Size(3, 3), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
  // Handedness: the printed side is seen from the target's +z side, so in the image (y down) the
  // cross product (p1 - p0) x (pc - p0) of the row direction (+x) and the column direction (+y) is
  // negative. A board is its own mirror image and OpenCV may list the corners with the other
  // handedness; then each row is reversed.
  {
    const cv::Point2f a = corners[1] - corners[0], b = corners[cols] - corners[0];
    if (a.x * b.y - a.y * b.x > 0)
      for (int r = 0; r < rows; ++r) std::reverse(corners.begin() + r * cols, corners.begin() + (r + 1) * cols);
  }
  // Orientation: the square diagonally outside corner 0 is dark. It is centred at
  // p0 - (p1 - p0) / 2 - (pc - p0) / 2 (p1 the next corner in the row, pc the first of the next row);
  // the square beside it, at p0 + (p1 - p0) / 2 - (pc - p0) / 2, has the other colour. After a half
  // turn the roles of the two ends swap, so comparing the two decides the order.
  auto sample = [&](const cv::Point2f& p) {
    const int x = cvRound(p.x), y = cvRound(p.y);
    if (x < 0 || y < 0 || x >= grey.cols || y >= grey.rows) return -1.0;
    return static_cast<double>(grey.at<uint8_t>(y, x));
  };
  const cv::Point2f p0 = corners[0], p1 = corners[1], pc = corners[cols];
  const cv::Point2f outside = p0 - 0.5f * (p1 - p0) - 0.5f * (pc - p0);
  const cv::Point2f beside = p0 + 0.5f * (p1 - p0) - 0.5f * (pc - p0);
  // Where those fall off the image, the two inner squares at corner 0 decide (the one diagonally
  // inside has the colour of the outside one).
  const cv::Point2f inside = p0 + 0.5f * (p1 - p0) + 0.5f * (pc - p0);
  const cv::Point2f inside_beside = p0 - 0.5f * (p1 - p0) + 0.5f * (pc - p0);
  double dark = sample(outside), light = sample(beside);
  if (dark < 0 || light < 0) dark = sample(inside), light = sample(inside_beside);
  const bool flip = dark > light;
  if (flip) std::reverse(corners.begin(), corners.end());
  for (int i = 0; i < rows * cols; ++i) {
    out.ids.push_back(i);
    out.uv.emplace_back(corners[i].x, corners[i].y);
  }
  out.accepted = true;
  return out;
}

}  // namespace vical

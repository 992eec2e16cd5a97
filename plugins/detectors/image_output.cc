#include "plugins/detectors/image_output.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "core/io/image_codec.h"
#include "core/util/error.h"
#include "plugins/detectors/grey_image.h"

namespace vical {

void WriteDetectionOverlay(const std::string& path, const ImageView& image, const TargetDetection& d) {
  cv::Mat colour;
  cv::cvtColor(ToGrey8(image), colour, cv::COLOR_GRAY2BGR);
  const cv::Scalar colour_ok(60, 200, 60), colour_bad(40, 40, 230);
  const cv::Scalar& c = d.accepted ? colour_ok : colour_bad;
  const double scale = std::max(0.7, image.width / 1100.0);
  for (size_t k = 0; k < d.ids.size(); ++k) {
    const cv::Point2d p(d.uv[k].x(), d.uv[k].y());
    cv::circle(colour, p, 3, c, 1, cv::LINE_AA);
    cv::putText(colour, std::to_string(d.ids[k]), p + cv::Point2d(4, -4), cv::FONT_HERSHEY_PLAIN, scale, c, 1, cv::LINE_AA);
  }
  const std::string text = (d.accepted ? "accepted: " : "rejected: ") + std::to_string(d.ids.size()) + " corners" +
                           (d.reason.empty() ? "" : "; " + d.reason);
  cv::putText(colour, text, cv::Point(8, 18), cv::FONT_HERSHEY_PLAIN, 1.0, c, 1, cv::LINE_AA);
  WriteImageFile(path, colour);
}

void WriteCoverageHeatMap(const std::string& path, const CameraCoverage& cov, const CoverageOptions& options) {
  if (cov.heat_cols == 0 || cov.heat_rows == 0) VICAL_THROW(path << ": empty coverage");
  cv::Mat counts(cov.heat_rows, cov.heat_cols, CV_32F);
  for (int r = 0; r < cov.heat_rows; ++r)
    for (int c = 0; c < cov.heat_cols; ++c) counts.at<float>(r, c) = static_cast<float>(cov.heat[r * cov.heat_cols + c]);
  double max_count = 0;
  cv::minMaxLoc(counts, nullptr, &max_count);
  cv::Mat scaled;
  // Square-root scale so that sparsely covered cells stay visible next to the busiest ones.
  cv::sqrt(counts / std::max(1.0, max_count), scaled);
  cv::Mat grey8;
  scaled.convertTo(grey8, CV_8U, 255.0);
  cv::Mat big;
  cv::resize(grey8, big, cv::Size(cov.heat_cols * cov.heat_cell_px, cov.heat_rows * cov.heat_cell_px), 0, 0,
             cv::INTER_NEAREST);
  cv::Mat colour;
  cv::applyColorMap(big, colour, cv::COLORMAP_VIRIDIS);
  colour.setTo(cv::Scalar(0, 0, 0), big == 0);
  colour = colour(cv::Rect(0, 0, std::min(colour.cols, cov.width), std::min(colour.rows, cov.height))).clone();
  const cv::Scalar grid(200, 200, 200);
  for (int k = 1; k < options.coverage_cols; ++k) {
    const int x = k * cov.width / options.coverage_cols;
    cv::line(colour, {x, 0}, {x, cov.height - 1}, grid, 1);
  }
  for (int k = 1; k < options.coverage_rows; ++k) {
    const int y = k * cov.height / options.coverage_rows;
    cv::line(colour, {0, y}, {cov.width - 1, y}, grid, 1);
  }
  const std::string text = cov.camera + ": " + std::to_string(cov.corners) + " corners, " +
                           std::to_string(cov.regions_covered) + "/" + std::to_string(cov.regions) + " regions";
  cv::putText(colour, text, cv::Point(8, 18), cv::FONT_HERSHEY_PLAIN, 1.0, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  WriteImageFile(path, colour);
}

std::string WriteVideo(const std::string& path, const std::vector<std::string>& png_files, double fps) {
  if (png_files.empty()) return "no overlays to join";
  std::string problem;
  const cv::Mat first = ReadImageFile(png_files.front(), ImageMode::kColour8, &problem);
  if (first.empty()) return png_files.front() + ": " + problem;
  try {
    MjpegAviWriter video(path, fps, first.cols, first.rows);
    for (const auto& f : png_files) {
      const cv::Mat m = ReadImageFile(f, ImageMode::kColour8, &problem);
      if (m.size() == first.size()) video.Write(m);
    }
    video.Close();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace vical

#pragma once
// AprilGrid detection (tag36h11 with Kalibr's two-bit black border, Debian's libapriltag) with
// Kalibr's point-id layout: each tag's
// four corners become the grid points of plugins/targets/grid_targets.h, refined to sub-pixel
// accuracy with OpenCV's cornerSubPix. Tags whose id is not in the grid, and ids seen twice, are
// rejected; a frame needs at least max(tagRows, tagCols) + 1 tags (Kalibr's rule).
#include <map>
#include <opencv2/core.hpp>
#include <memory>
#include <vector>

#include "core/sensors/detector.h"
#include "plugins/targets/grid_targets.h"

namespace vical {

struct AprilGridDetectorOptions {
  double quad_decimate = 2.0;  // libapriltag's decimation of the first pass's quad search
  int max_hamming = 2;         // bit errors corrected in a tag code (tag36h11 codes differ in >= 11)
  bool refine_subpixel = true;
  bool search_board_region = true;  // shrunk passes search only around the tags already found
  double shrunk_quad_decimate = 1.5;  // quad search of the first shrunk pass (edges refined at full resolution)
};

class AprilGridDetector final : public TargetDetector {
 public:
  AprilGridDetector(std::shared_ptr<const AprilGridTarget> target, AprilGridDetectorOptions options = {});
  ~AprilGridDetector() override;
  TargetDetection Detect(const ImageView& image) const override;
  std::string Describe() const override;
  int min_tags() const;

 private:
  struct Found {
    int hamming = 99;
    bool from_shrunk = false;
    std::vector<Eigen::Vector2d> corners;
  };
  // The part of the image where the board lies, from the tags found so far (all of it for < 2).
  cv::Rect BoardRegion(const std::map<int, Found>& tags, const cv::Size& size) const;
  // False when neighbouring tags are not where the grid puts them (wrong tagRows/tagCols).
  bool LayoutMatchesGrid(const std::map<int, std::vector<Eigen::Vector2d>>& tags) const;
  std::shared_ptr<const AprilGridTarget> target_;
  AprilGridDetectorOptions options_;
};

}  // namespace vical

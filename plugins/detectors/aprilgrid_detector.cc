#include "plugins/detectors/aprilgrid_detector.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

#include "core/util/error.h"
#include "plugins/detectors/grey_image.h"

namespace vical {
namespace {

// One libapriltag detector per thread: apriltag_detector_t is not safe for concurrent use, and
// building the tag family's decode table costs more than detecting in a small image.
struct ApriltagState {
  apriltag_family_t* family = nullptr;
  apriltag_detector_t* detector = nullptr;
  ApriltagState() {
    family = tag36h11_create();
    // Kalibr's AprilGrid prints tag36h11 codes with a black border two bits wide, where
    // libapriltag's family has one: the black square is 10 bits across instead of 8, with the 6x6
    // data bits one bit further in. The codes (and libapriltag's decode table) are the same.
    family->width_at_border += 2;
    family->total_width += 2;
    for (uint32_t i = 0; i < family->nbits; ++i) {
      family->bit_x[i] += 1;
      family->bit_y[i] += 1;
    }
    detector = apriltag_detector_create();
    apriltag_detector_add_family_bits(detector, family, 2);
    detector->nthreads = 1;  // frames are detected in parallel instead
    detector->refine_edges = 1;
  }
  ~ApriltagState() {
    apriltag_detector_destroy(detector);
    tag36h11_destroy(family);
  }
};

ApriltagState& ThreadState() {
  thread_local ApriltagState s;
  return s;
}

// libapriltag lists a tag's corners p[0..3] counter-clockwise in the image starting at the tag's
// (-1, +1) corner: Kalibr's lower-left, lower-right, upper-right, upper-left, i.e. the order of
// AprilGridTarget::TagCorners (checked by PnP on a real EuRoC frame and on rendered targets in
// detectors_test.cc).

}  // namespace

AprilGridDetector::AprilGridDetector(std::shared_ptr<const AprilGridTarget> target, AprilGridDetectorOptions options)
    : target_(std::move(target)), options_(options) {
  VICAL_CHECK(target_);
  if (target_->tag_rows() * target_->tag_cols() > 587)
    VICAL_THROW("aprilgrid: " << target_->tag_rows() << "x" << target_->tag_cols()
                              << " tags needs more ids than tag36h11 has (587)");
}

AprilGridDetector::~AprilGridDetector() = default;

bool AprilGridDetector::LayoutMatchesGrid(const std::map<int, std::vector<Eigen::Vector2d>>& tags) const {
  // Each tag's four corners give the homography from the target plane to the image around that
  // tag; it predicts where the tag's right and upper neighbours in the grid are. Over one tag pitch
  // lens distortion and perspective change that prediction by a small fraction of a tag, while a
  // grid of the wrong width puts the "neighbour" a whole tag away (vertically for every pair,
  // horizontally where rows wrap). Correct grids give practically all pairs consistent.
  const int cols = target_->tag_cols();
  int tested[2] = {0, 0}, consistent[2] = {0, 0};
  for (const auto& [id, corners] : tags) {
    const auto ids_a = target_->TagCorners(id);
    std::vector<cv::Point2f> plane(4), image(4);
    double edge = 0;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d p = target_->Point(ids_a[k]);
      plane[k] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
      image[k] = cv::Point2f(static_cast<float>(corners[k].x()), static_cast<float>(corners[k].y()));
      edge += (corners[k] - corners[(k + 1) % 4]).norm() / 4;
    }
    const cv::Mat H = cv::getPerspectiveTransform(plane, image);
    const int neighbours[2] = {(id % cols + 1 < cols) ? id + 1 : -1, id + cols};
    for (int dir = 0; dir < 2; ++dir) {
      const auto it = tags.find(neighbours[dir]);
      if (neighbours[dir] < 0 || it == tags.end()) continue;
      Eigen::Vector2d centre_plane = Eigen::Vector2d::Zero(), centre_image = Eigen::Vector2d::Zero();
      for (int k = 0; k < 4; ++k) {
        centre_plane += target_->Point(target_->TagCorners(it->first)[k]).head<2>() / 4;
        centre_image += it->second[k] / 4;
      }
      const double x = centre_plane.x(), y = centre_plane.y();
      const double w = H.at<double>(2, 0) * x + H.at<double>(2, 1) * y + H.at<double>(2, 2);
      const Eigen::Vector2d predicted((H.at<double>(0, 0) * x + H.at<double>(0, 1) * y + H.at<double>(0, 2)) / w,
                                      (H.at<double>(1, 0) * x + H.at<double>(1, 1) * y + H.at<double>(1, 2)) / w);
      ++tested[dir];
      if ((predicted - centre_image).norm() < 0.5 * edge) ++consistent[dir];
    }
  }
  for (int dir = 0; dir < 2; ++dir)
    if (tested[dir] >= 3 && 2 * consistent[dir] < tested[dir]) return false;
  return true;
}

cv::Rect AprilGridDetector::BoardRegion(const std::map<int, Found>& tags, const cv::Size& size) const {
  const cv::Rect all(0, 0, size.width, size.height);
  if (tags.size() < 2) return all;
  // The homography of the tags found so far maps the board's outline, grown by one tag on each
  // side, into the image; its bounding box, with the found corners and a tag's margin, is searched.
  std::vector<cv::Point2f> plane, image;
  double edge = 0;
  for (const auto& [id, f] : tags) {
    const auto ids = target_->TagCorners(id);
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d p = target_->Point(ids[k]);
      plane.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
      image.emplace_back(static_cast<float>(f.corners[k].x()), static_cast<float>(f.corners[k].y()));
      edge += (f.corners[k] - f.corners[(k + 1) % 4]).norm();
    }
  }
  edge /= static_cast<double>(image.size());
  const cv::Mat H = cv::findHomography(plane, image, 0);
  if (H.empty()) return all;
  Eigen::Vector2d lo = target_->Point(0).head<2>(), hi = lo;
  for (int id = 1; id < target_->num_points(); ++id) {
    lo = lo.cwiseMin(target_->Point(id).head<2>());
    hi = hi.cwiseMax(target_->Point(id).head<2>());
  }
  const double tag = (hi.x() - lo.x()) / target_->tag_cols();  // one tag pitch
  lo.array() -= tag;
  hi.array() += tag;
  const std::vector<cv::Point2f> outline = {{float(lo.x()), float(lo.y())}, {float(hi.x()), float(lo.y())},
                                            {float(hi.x()), float(hi.y())}, {float(lo.x()), float(hi.y())}};
  std::vector<cv::Point2f> projected;
  cv::perspectiveTransform(outline, projected, H);
  for (const auto& p : projected)
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) return all;
  projected.insert(projected.end(), image.begin(), image.end());
  const cv::Rect box = cv::boundingRect(projected);
  const int margin = static_cast<int>(std::ceil(2 * edge));
  const cv::Rect grown(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin);
  return grown & all;
}

int AprilGridDetector::min_tags() const { return std::max(target_->tag_rows(), target_->tag_cols()) + 1; }

std::string AprilGridDetector::Describe() const {
  // Raise the version when the detection changes what it returns for the same image.
  return "aprilgrid detector 3 (libapriltag tag36h11, 3 passes, quad_decimate " + std::to_string(options_.quad_decimate) +
         ", max_hamming " + std::to_string(options_.max_hamming) + ", subpixel " +
         std::to_string(options_.refine_subpixel) + ", board region " + std::to_string(options_.search_board_region) +
         ", shrunk decimate " + std::to_string(options_.shrunk_quad_decimate) +
         ", layout check)";
}

TargetDetection AprilGridDetector::Detect(const ImageView& image) const {
  const cv::Mat grey = ToGrey8(image);
  ApriltagState& st = ThreadState();
  TargetDetection out;
  const int n_tags = target_->tag_rows() * target_->tag_cols();
  // Two or three passes: the image itself (quad search decimated), the image with dark regions
  // shrunk by one pixel (a 3x3 cross) with the quad search at 1/1.5 resolution, and, while tags are
  // still missing, the shrunk image at half resolution (quad edges are refined on the full image). In an AprilGrid the small squares between tags touch the tags' corners; where
  // blur joins them the tag's black border is no longer a quadrilateral and libapriltag's quad
  // search misses it. The shrunk image separates them (its bits decode less reliably, so an earlier
  // pass's detection of a tag is preferred). Measured on the real images: the first pass alone finds
  // 35 of 36 tags on euroc_0 and 13 / 0 on the TUM-VI frames, all passes 36 on each; the half
  // resolution shrunk pass recovers blurred frames. Corners are refined on the original image.
  cv::Mat shrunk;
  cv::dilate(grey, shrunk, cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)));
  struct Pass {
    const cv::Mat* image;
    float decimate;
  };
  const Pass passes[] = {{&grey, static_cast<float>(options_.quad_decimate)}, {&shrunk, static_cast<float>(options_.shrunk_quad_decimate)},
                         {&shrunk, 2.0f}};
  std::map<int, Found> tags;  // id -> best detection, corners in Kalibr's order
  std::map<int, int> seen;    // id -> detections in the pass that saw it most often
  int bad_id = 0, bad_code = 0;
  for (const Pass& pass : passes) {
    const bool shrunk_pass = pass.image == &shrunk;
    // The half-resolution shrunk pass only while tags are missing.
    if (shrunk_pass && pass.decimate > 1.0f && static_cast<int>(tags.size()) == n_tags) break;
    st.detector->quad_decimate = pass.decimate;
    // The shrunk passes search only where the board can be: around the tags found so far.
    const cv::Rect roi = shrunk_pass && options_.search_board_region ? BoardRegion(tags, grey.size())
                                                                      : cv::Rect(0, 0, grey.cols, grey.rows);
    const cv::Mat searched = (*pass.image)(roi);
    image_u8_t im{searched.cols, searched.rows, static_cast<int32_t>(searched.step[0]), searched.data};
    zarray_t* found = apriltag_detector_detect(st.detector, &im);
    std::map<int, int> seen_here;
    int bad_id_here = 0, bad_code_here = 0;
    for (int i = 0; i < zarray_size(found); ++i) {
      apriltag_detection_t* det;
      zarray_get(found, i, &det);
      if (det->hamming > options_.max_hamming) {
        ++bad_code_here;
        continue;
      }
      if (det->id >= n_tags) {
        ++bad_id_here;
        out.max_foreign_id = std::max(out.max_foreign_id, det->id);
        continue;
      }
      ++seen_here[det->id];
      Found& f = tags[det->id];
      // Geometry from a shrunk pass wins: where a tag touches a corner square in the image, the
      // first pass's quad can take in the square and put that tag corner at the square's far corner.
      const bool better = (shrunk_pass && !f.from_shrunk) || (shrunk_pass == f.from_shrunk && det->hamming < f.hamming);
      if (better) {
        f.hamming = det->hamming;
        f.from_shrunk = shrunk_pass;
        f.corners.resize(4);
        for (int k = 0; k < 4; ++k)
          f.corners[k] = Eigen::Vector2d(det->p[k][0] + roi.x, det->p[k][1] + roi.y);
      }
    }
    apriltag_detections_destroy(found);
    for (const auto& [id, n] : seen_here) seen[id] = std::max(seen[id], n);
    bad_id = std::max(bad_id, bad_id_here);
    bad_code = std::max(bad_code, bad_code_here);
  }
  for (const auto& [id, n] : seen) out.elements_found += n;
  out.elements_found += bad_id + bad_code;
  int duplicates = 0;
  for (const auto& [id, count] : seen)
    if (count > 1) {
      tags.erase(id);
      duplicates += count;
    }
  out.elements_rejected = bad_id + bad_code + duplicates;
  std::map<int, std::vector<Eigen::Vector2d>> tag_corners;
  for (const auto& [id, f] : tags) tag_corners[id] = f.corners;
  out.layout_mismatch = !LayoutMatchesGrid(tag_corners);

  // Sub-pixel refinement with a window a fraction of the tag's size in the image.
  std::vector<cv::Point2f> pts;
  std::vector<int> ids;
  double edge_sum = 0;
  for (const auto& [id, f] : tags) {
    const auto& c = f.corners;
    const auto corner_ids = target_->TagCorners(id);
    for (int k = 0; k < 4; ++k) {
      ids.push_back(corner_ids[k]);
      pts.emplace_back(static_cast<float>(c[k].x()), static_cast<float>(c[k].y()));
      edge_sum += (c[k] - c[(k + 1) % 4]).norm();
    }
  }
  if (options_.refine_subpixel && !pts.empty()) {
    // The search window stays within a third of the corner squares' size in the image: the
    // squares' other corners are as strong as the tag corner and a wider window drifts to them.
    const double edge = edge_sum / pts.size();
    const double square = target_->tag_spacing() > 0 ? edge * target_->tag_spacing() : edge / 3.0;
    const int win = std::clamp(static_cast<int>(std::lround(square / 3.0)), 2, 6);
    const std::vector<cv::Point2f> before = pts;
    cv::cornerSubPix(grey, pts, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
    // A corner the refinement moved by more than a quarter of a corner square (at least 1.5 px)
    // went to another image corner; it is dropped rather than trusted.
    const double max_move = std::max(1.5, square / 4.0);
    std::vector<cv::Point2f> kept_pts;
    std::vector<int> kept_ids;
    for (size_t k = 0; k < pts.size(); ++k)
      if (std::hypot(pts[k].x - before[k].x, pts[k].y - before[k].y) <= max_move) {
        kept_pts.push_back(pts[k]);
        kept_ids.push_back(ids[k]);
      }
    pts.swap(kept_pts);
    ids.swap(kept_ids);
  }
  std::vector<size_t> order(ids.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return ids[a] < ids[b]; });
  for (size_t i : order) {
    out.ids.push_back(ids[i]);
    out.uv.emplace_back(pts[i].x, pts[i].y);
  }
  const int good = static_cast<int>(tags.size());
  out.accepted = good >= min_tags() && !out.layout_mismatch;
  std::string why;
  if (out.layout_mismatch)
    why = "the tags do not lie where a " + std::to_string(target_->tag_rows()) + "x" +
          std::to_string(target_->tag_cols()) + " grid puts them (tagRows/tagCols of the target YAML wrong?)";
  else
  if (!out.accepted) why = std::to_string(good) + " tags of the grid, fewer than the " + std::to_string(min_tags()) + " needed";
  if (bad_id) why += std::string(why.empty() ? "" : "; ") + std::to_string(bad_id) + " tags with ids outside the grid";
  if (duplicates) why += std::string(why.empty() ? "" : "; ") + std::to_string(duplicates) + " tags with a repeated id";
  if (bad_code) why += std::string(why.empty() ? "" : "; ") + std::to_string(bad_code) + " tags with too many bit errors";
  out.reason = why;
  return out;
}

}  // namespace vical

#include "plugins/detectors/checkerboard_detector.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/util/error.h"
#include "plugins/detectors/grey_image.h"

namespace vical {

void CheckerboardDetectorOptions::Check() const {
  if (full_detection_every < 1) VICAL_THROW("checkerboard detector: full_detection_every must be at least 1");
  if (!(max_track_gap_s >= 0)) VICAL_THROW("checkerboard detector: max_track_gap_s must not be negative");
  if (!(min_contrast > 0)) VICAL_THROW("checkerboard detector: min_contrast must be positive");
}

namespace {

using Corners = std::vector<cv::Point2f>;

// The corner grid of one board in an image, row-major, `cols` corners per row.
class Board {
 public:
  Board(const cv::Mat& grey, int rows, int cols, double min_contrast)
      : grey_(grey), rows_(rows), cols_(cols), min_contrast_(min_contrast) {}

  // Rows of `cols` corners with the target's handedness: the printed side seen from its +z side, so
  // in the image (y down) the row direction (+x) crossed with the column direction (+y) is
  // negative. A board is its own mirror image and OpenCV may list it either way.
  void FixHandedness(Corners* p) const {
    double area = 0;
    for (int r = 0; r + 1 < rows_; ++r)
      for (int c = 0; c + 1 < cols_; ++c) {
        const cv::Point2f a = At(*p, r, c + 1) - At(*p, r, c), b = At(*p, r + 1, c) - At(*p, r, c);
        area += a.x * b.y - a.y * b.x;
      }
    if (area > 0)
      for (int r = 0; r < rows_; ++r) std::reverse(p->begin() + r * cols_, p->begin() + (r + 1) * cols_);
  }

  // Neighbouring spacings along every row and column change smoothly; returns the problem, or ""
  // (and the smallest spacing in *min_spacing).
  std::string CheckGrid(const Corners& p, double* min_spacing) const {
    double smallest = 1e30;
    for (int r = 0; r < rows_; ++r)
      for (int c = 0; c < cols_; ++c) {
        if (c + 1 < cols_) smallest = std::min<double>(smallest, cv::norm(At(p, r, c + 1) - At(p, r, c)));
        if (r + 1 < rows_) smallest = std::min<double>(smallest, cv::norm(At(p, r + 1, c) - At(p, r, c)));
      }
    if (smallest < 3) return "corners closer than 3 px";
    auto check = [&](const cv::Point2f& a, const cv::Point2f& b, const cv::Point2f& c) -> bool {
      const double s1 = cv::norm(b - a), s2 = cv::norm(c - b);
      // Second difference against the spacing: perspective and lens distortion change the spacing
      // by well under 40 % from one corner to the next on any board that can be detected at all.
      return cv::norm(a - 2 * b + c) <= 0.4 * std::max(s1, s2) && std::min(s1, s2) > 0.5 * std::max(s1, s2);
    };
    for (int r = 0; r < rows_; ++r)
      for (int c = 1; c + 1 < cols_; ++c)
        if (!check(At(p, r, c - 1), At(p, r, c), At(p, r, c + 1))) return "corners of row " + std::to_string(r) + " do not lie on a smooth grid";
    for (int c = 0; c < cols_; ++c)
      for (int r = 1; r + 1 < rows_; ++r)
        if (!check(At(p, r - 1, c), At(p, r, c), At(p, r + 1, c))) return "corners of column " + std::to_string(c) + " do not lie on a smooth grid";
    *min_spacing = smallest;
    return "";
  }

  // Contrast (expected light minus expected dark) of every pair of adjacent squares inside the
  // image, for the order in `p`; square (i, j), i in -1..rows-1, j in -1..cols-1, is dark where i + j
  // is even.
  std::vector<double> PairContrasts(const Corners& p) const {
    const int R = rows_ + 1, C = cols_ + 1;
    std::vector<double> value(static_cast<size_t>(R) * C, NAN);
    for (int i = -1; i < rows_; ++i)
      for (int j = -1; j < cols_; ++j) {
        const cv::Point2f q[4] = {Extended(p, i, j), Extended(p, i, j + 1), Extended(p, i + 1, j), Extended(p, i + 1, j + 1)};
        const cv::Point2f m = 0.25f * (q[0] + q[1] + q[2] + q[3]);
        double sum = SampleAt(m);
        for (const auto& corner : q) sum += SampleAt(m + 0.35f * (corner - m));
        value[static_cast<size_t>(i + 1) * C + (j + 1)] = sum / 5;
      }
    std::vector<double> out;
    auto pair = [&](int i1, int j1, int i2, int j2) {
      const double a = value[static_cast<size_t>(i1 + 1) * C + j1 + 1], b = value[static_cast<size_t>(i2 + 1) * C + j2 + 1];
      if (std::isnan(a) || std::isnan(b)) return;
      const bool a_dark = ((i1 + j1) % 2 + 2) % 2 == 0;
      out.push_back(a_dark ? b - a : a - b);
    };
    for (int i = -1; i < rows_; ++i)
      for (int j = -1; j < cols_; ++j) {
        if (j + 1 < cols_) pair(i, j, i, j + 1);
        if (i + 1 < rows_) pair(i, j, i + 1, j);
      }
    return out;
  }

  // Orientation from the colours (a half turn where `allow_turn` and the colouring says so) and
  // verification; returns the problem or "".
  std::string Orient(Corners* p, bool allow_turn) const {
    std::vector<double> d = PairContrasts(*p);
    const size_t inner = static_cast<size_t>(2 * rows_ * cols_ - rows_ - cols_);  // pairs of the inner squares
    if (d.size() < inner) return "too few squares inside the image";
    std::vector<double> sorted = d;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    double median = sorted[sorted.size() / 2];
    if (median < 0 && allow_turn) {
      std::reverse(p->begin(), p->end());
      for (double& v : d) v = -v;
      median = -median;
    }
    if (median < min_contrast_) {
      std::ostringstream s;
      s << (median < 0 ? "square colours say the board turned by half a turn" : "squares have too little contrast")
        << " (median " << median << " grey levels)";
      return s.str();
    }
    const double floor = std::max(0.25 * median, 0.25 * min_contrast_);
    const long bad = std::count_if(d.begin(), d.end(), [&](double v) { return v < floor; });
    if (bad > 0)
      return std::to_string(bad) + " of " + std::to_string(d.size()) +
             " pairs of adjacent squares do not show the board's colouring (occluded, or corners on the wrong squares)";
    return "";
  }

  // Sub-pixel refinement. cornerSubPix with a wide window (0.4 of the corner spacing) pulls corners
  // that start a few pixels off onto the image's corners; then each corner is moved to the point
  // about which the image is most nearly point-symmetric (SymmetryRefine): a checkerboard corner
  // seen through any locally affine mapping, blurred by any symmetric kernel (defocus, motion blur
  // along a line), is symmetric about itself under a half turn, so the estimate does not depend on
  // the blur, where cornerSubPix's gradient condition is biased by it (median errors on rendered
  // frames: 0.02-0.03 px against 0.05-0.09 px for cornerSubPix and 0.035 px for the sector
  // detector's own refinement). Each corner is checked: refined again from 1.2 px away it must come
  // back to within 0.3 px, and it must not have moved by more than half the spacing. Returns the
  // problem or "".
  std::string Refine(Corners* p, double spacing) const {
    const Corners start = *p;
    cv::cornerSubPix(grey_, *p, cv::Size(std::clamp(static_cast<int>(0.4 * spacing), 3, 15), std::clamp(static_cast<int>(0.4 * spacing), 3, 15)),
                     cv::Size(-1, -1), cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.01));
    const int radius = std::clamp(static_cast<int>(std::lround(0.35 * spacing)), 3, 12);
    SymmetryRefine(p, radius);
    Corners again = *p;
    for (auto& q : again) q += cv::Point2f(0.9f, -0.8f);
    SymmetryRefine(&again, radius);
    for (size_t i = 0; i < p->size(); ++i) {
      if (cv::norm((*p)[i] - start[i]) > 0.5 * spacing) return "corner " + std::to_string(i) + " moved by more than half a square while refined";
      if (cv::norm((*p)[i] - again[i]) > 0.3) return "corner " + std::to_string(i) + " has no corner structure at sub-pixel level";
      if (!Inside((*p)[i], 6.0f)) return "corner " + std::to_string(i) + " too close to the image border";
    }
    return "";
  }

  bool Inside(const cv::Point2f& q, float margin) const {
    return q.x >= margin && q.y >= margin && q.x <= grey_.cols - 1 - margin && q.y <= grey_.rows - 1 - margin;
  }

 private:
  const cv::Point2f& At(const Corners& p, int r, int c) const { return p[static_cast<size_t>(r) * cols_ + c]; }

  // Corner (r, c) of the grid extended linearly by rows and columns outside it.
  cv::Point2f Extended(const Corners& p, int r, int c) const {
    const int rr = std::clamp(r, 0, rows_ - 1), cc = std::clamp(c, 0, cols_ - 1);
    cv::Point2f q = At(p, rr, cc);
    if (r < 0) q += static_cast<float>(-r) * (At(p, 0, cc) - At(p, 1, cc));
    if (r >= rows_) q += static_cast<float>(r - rows_ + 1) * (At(p, rows_ - 1, cc) - At(p, rows_ - 2, cc));
    if (c < 0) q += static_cast<float>(-c) * (At(p, rr, 0) - At(p, rr, 1));
    if (c >= cols_) q += static_cast<float>(c - cols_ + 1) * (At(p, rr, cols_ - 1) - At(p, rr, cols_ - 2));
    return q;
  }

  // Gauss-Newton on sum_d w(d) (I(q + d) - I(q - d))^2 over the offsets d of a disc of `radius` px
  // (Gaussian weights of sigma radius / 2), with the image and its Sobel gradients sampled
  // bilinearly. Near the image border the disc shrinks to fit (down to 3 px); a corner whose window
  // still leaves the image stays where it is (and fails the checks).
  void SymmetryRefine(Corners* pts, int radius) const {
    cv::Rect box = cv::boundingRect(*pts);
    const int pad = radius + 4;
    box = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) & cv::Rect(0, 0, grey_.cols, grey_.rows);
    if (box.width < 3 || box.height < 3) return;
    cv::Mat roi, gx, gy;
    grey_(box).convertTo(roi, CV_32F);
    cv::Sobel(roi, gx, CV_32F, 1, 0, 3, 1.0 / 8);
    cv::Sobel(roi, gy, CV_32F, 0, 1, 3, 1.0 / 8);
    auto sample = [&](const cv::Mat& m, float x, float y, bool* ok) -> float {
      x -= box.x;
      y -= box.y;
      if (!(x >= 0 && y >= 0 && x < m.cols - 1 && y < m.rows - 1)) {
        *ok = false;
        return 0;
      }
      const int xi = static_cast<int>(x), yi = static_cast<int>(y);
      const float fx = x - xi, fy = y - yi;
      const float* r0 = m.ptr<float>(yi) + xi;
      const float* r1 = m.ptr<float>(yi + 1) + xi;
      return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
    };
    for (auto& p : *pts) {
      cv::Point2f q = p;
      const float to_border = std::min({q.x, q.y, grey_.cols - 1 - q.x, grey_.rows - 1 - q.y});
      const int r = std::min(radius, static_cast<int>(to_border) - 3);
      if (r < 3) continue;
      const double two_sigma_sq = 2 * (0.5 * r) * (0.5 * r);
      for (int it = 0; it < 10; ++it) {
        double h00 = 0, h01 = 0, h11 = 0, b0 = 0, b1 = 0;
        bool ok = true;
        for (int dy = -r; dy <= r && ok; ++dy)
          for (int dx = 0; dx <= r; ++dx) {
            if (dx == 0 && dy <= 0) continue;  // each pair (d, -d) once
            const int d2 = dx * dx + dy * dy;
            if (d2 > r * r) continue;
            const double w = std::exp(-d2 / two_sigma_sq);
            const float ax = q.x + dx, ay = q.y + dy, bx = q.x - dx, by = q.y - dy;
            const double r = sample(roi, ax, ay, &ok) - sample(roi, bx, by, &ok);
            const double jx = sample(gx, ax, ay, &ok) - sample(gx, bx, by, &ok);
            const double jy = sample(gy, ax, ay, &ok) - sample(gy, bx, by, &ok);
            h00 += w * jx * jx, h01 += w * jx * jy, h11 += w * jy * jy, b0 += w * jx * r, b1 += w * jy * r;
          }
        const double det = h00 * h11 - h01 * h01;
        if (!ok || !(det > 1e-12)) break;
        const double sx = -(h11 * b0 - h01 * b1) / det, sy = -(h00 * b1 - h01 * b0) / det;
        q.x += static_cast<float>(std::clamp(sx, -1.0, 1.0));
        q.y += static_cast<float>(std::clamp(sy, -1.0, 1.0));
        if (sx * sx + sy * sy < 1e-6) break;
      }
      p = q;
    }
  }

  double SampleAt(const cv::Point2f& q) const {
    if (!(q.x >= 0 && q.y >= 0 && q.x < grey_.cols - 1 && q.y < grey_.rows - 1)) return NAN;
    const int x = static_cast<int>(q.x), y = static_cast<int>(q.y);
    const double fx = q.x - x, fy = q.y - y;
    const uint8_t* r0 = grey_.ptr<uint8_t>(y) + x;
    const uint8_t* r1 = grey_.ptr<uint8_t>(y + 1) + x;
    return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  }

  const cv::Mat& grey_;
  int rows_, cols_;
  double min_contrast_;
};

TargetDetection ToDetection(const Corners& p) {
  TargetDetection out;
  out.elements_found = 1;
  for (size_t i = 0; i < p.size(); ++i) {
    out.ids.push_back(static_cast<int>(i));
    out.uv.emplace_back(p[i].x, p[i].y);
  }
  out.accepted = true;
  return out;
}

// Full detection on a grey image: the classic detector, then the sector detector; the corners of
// the first that passes the checks, refined. *corners gets them.
TargetDetection DetectBoard(const cv::Mat& grey, const CheckerboardTarget& target, const CheckerboardDetectorOptions& o,
                            Corners* corners) {
  const int rows = target.point_rows(), cols = target.point_cols();
  const Board board(grey, rows, cols, o.min_contrast);
  std::string problem = "no " + std::to_string(rows) + "x" + std::to_string(cols) + " board found";
  auto accept = [&](Corners p) -> bool {
    if (static_cast<int>(p.size()) != rows * cols) return false;
    board.FixHandedness(&p);
    double spacing = 0;
    std::string why = board.CheckGrid(p, &spacing);
    if (why.empty()) why = board.Refine(&p, spacing);
    if (why.empty()) why = board.CheckGrid(p, &spacing);
    if (why.empty()) why = board.Orient(&p, /*allow_turn=*/true);
    if (!why.empty()) {
      problem = "board found but rejected: " + why;
      return false;
    }
    *corners = std::move(p);
    return true;
  };
  Corners p;
  // No adaptive threshold and no fast check: on 752x480 frames with motion blur they find no board
  // that the plain threshold misses and take 50 times as long (about 200 ms against 4 ms).
  if (cv::findChessboardCorners(grey, cv::Size(cols, rows), p, 0) && accept(p))
    return ToDetection(*corners);
  // The sector detector's corners are refined with the same window as every other path, so that
  // detected and tracked corners agree (its own CALIB_CB_ACCURACY refinement triples its time).
  // It runs at half resolution on images of 640 px and wider (about 4 times faster; the corners are
  // refined at full resolution from twice their position).
  p.clear();
  const int flags = o.exhaustive ? cv::CALIB_CB_EXHAUSTIVE : 0;
  const bool half = grey.cols >= 640 && grey.rows >= 400;
  cv::Mat small;
  if (half) cv::pyrDown(grey, small);
  if (cv::findChessboardCornersSB(half ? small : grey, cv::Size(cols, rows), p, flags)) {
    if (half)
      for (auto& q : p) q = 2.0f * q;  // pyrDown centres output pixel i on input pixel 2i
    if (accept(p)) return ToDetection(*corners);
  }
  TargetDetection out;
  out.reason = problem;
  return out;
}

class CheckerboardTracker final : public DetectionTracker {
 public:
  // Holds the target and options itself: a tracker may outlive the detector that made it.
  CheckerboardTracker(std::shared_ptr<const CheckerboardTarget> target, const CheckerboardDetectorOptions& options)
      : target_(std::move(target)), options_(options) {}

  TargetDetection Next(const ImageView& image, int64_t t_ns) override {
    const cv::Mat grey = ToGrey8(image);
    const auto& o = options_;
    const int64_t max_gap_ns = static_cast<int64_t>(o.max_track_gap_s * 1e9);
    const bool follow = !history_.empty() && t_ns - history_.back().t_ns <= max_gap_ns;
    if (!follow) history_.clear();
    if (follow && since_full_ < o.full_detection_every) {
      TargetDetection d = Track(grey, t_ns);
      if (d.accepted) {
        ++since_full_;
        return d;
      }
    }
    Corners p;
    TargetDetection d = DetectBoard(grey, *target_, o, &p);
    since_full_ = 0;
    if (!d.accepted) {
      history_.clear();
      return d;
    }
    if (follow) {
      // The ids must stay with their corners from one frame to the next: the corners lie nearer the
      // previous frame's as listed than after a half turn.
      const Corners& prev = history_.back().p;
      double direct = 0, turned = 0;
      for (size_t i = 0; i < p.size(); ++i) {
        direct += cv::norm(p[i] - prev[i]);
        turned += cv::norm(p[p.size() - 1 - i] - prev[i]);
      }
      if (turned < direct) {
        history_.clear();
        TargetDetection r;
        r.elements_found = 1;
        r.reason = "board found but rejected: its ids are turned by half a turn against the previous frame's";
        return r;
      }
    }
    Push(t_ns, std::move(p));
    return d;
  }

 private:
  struct Seen {
    int64_t t_ns;
    Corners p;
  };

  TargetDetection Track(const cv::Mat& grey, int64_t t_ns) {
    const Board board(grey, target_->point_rows(), target_->point_cols(), options_.min_contrast);
    TargetDetection fail;
    // Constant image velocity of every corner over the last two frames.
    const Seen& last = history_.back();
    Corners p = last.p;
    if (history_.size() >= 2) {
      const Seen& before = history_[history_.size() - 2];
      const double s = double(t_ns - last.t_ns) / double(std::max<int64_t>(1, last.t_ns - before.t_ns));
      for (size_t i = 0; i < p.size(); ++i) p[i] += static_cast<float>(s) * (last.p[i] - before.p[i]);
    }
    double spacing = 0;
    if (!board.CheckGrid(p, &spacing).empty()) return fail;
    for (const auto& q : p)
      if (!board.Inside(q, 2.0f)) return fail;  // the board leaves the image: detect in full
    if (!board.Refine(&p, spacing).empty() || !board.CheckGrid(p, &spacing).empty()) return fail;
    if (!board.Orient(&p, /*allow_turn=*/false).empty()) return fail;
    TargetDetection d = ToDetection(p);
    d.tracked = true;
    Push(t_ns, std::move(p));
    return d;
  }

  void Push(int64_t t_ns, Corners p) {
    history_.push_back({t_ns, std::move(p)});
    if (history_.size() > 2) history_.erase(history_.begin());
  }

  std::shared_ptr<const CheckerboardTarget> target_;
  CheckerboardDetectorOptions options_;
  std::vector<Seen> history_;
  int since_full_ = 0;
};

}  // namespace

CheckerboardDetector::CheckerboardDetector(std::shared_ptr<const CheckerboardTarget> target,
                                           const CheckerboardDetectorOptions& options)
    : target_(std::move(target)), options_(options) {
  VICAL_CHECK(target_);
  options_.Check();
  if ((target_->point_rows() + target_->point_cols()) % 2 == 0)
    VICAL_THROW("checkerboard " << target_->point_rows() << "x" << target_->point_cols()
                                << " (targetRows x targetCols inner corners) looks the same after a half turn, so "
                                   "its point ids are ambiguous; use a board with targetRows + targetCols odd");
  if (target_->point_rows() < 2 || target_->point_cols() < 2)
    VICAL_THROW("checkerboard " << target_->point_rows() << "x" << target_->point_cols()
                                << ": at least 2x2 inner corners are needed");
}

std::string CheckerboardDetector::Describe() const {
  std::ostringstream s;
  s << "checkerboard detector 2 (findChessboardCorners, findChessboardCornersSB" << (options_.exhaustive ? " exhaustive" : "")
    << ", cornerSubPix, square-colour orientation, min contrast " << options_.min_contrast << "; tracking with a full "
    << "detection every " << options_.full_detection_every << " frames, gap " << options_.max_track_gap_s << " s)";
  return s.str();
}

TargetDetection CheckerboardDetector::Detect(const ImageView& image) const {
  Corners p;
  return DetectBoard(ToGrey8(image), *target_, options_, &p);
}

std::unique_ptr<DetectionTracker> CheckerboardDetector::CreateTracker() const {
  return std::make_unique<CheckerboardTracker>(target_, options_);
}

}  // namespace vical

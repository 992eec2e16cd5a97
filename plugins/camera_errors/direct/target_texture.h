#pragma once
// The target's printed pattern as the direct camera error sees it (2017 paper, eq. 18, for any
// target made of black rectangles on white: a checkerboard's squares, an AprilGrid's tag borders,
// bits and corner squares; Target::DarkRegions). A sample of the image does not see a point of the
// target but an area: the fraction of an axis-aligned box of half-widths (hx, hy) around (x, y)
// that is black is exact for disjoint rectangles (the overlap of two boxes is a product of two
// interval overlaps), continuous in (x, y) and piecewise linear, so the Gauss-Newton steps see the
// edges (a point sample's reflectance would have a zero derivative almost everywhere). The box is
// symmetric about its centre, so an edge's 50 % crossing is where the edge is, whatever the box's
// size: the filter widens edges, it does not move them.
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/sensors/target.h"

namespace vical::direct {

// The value of a scalar or of a ceres::Jet (its real part), for choosing which rectangles to visit.
inline double RealPart(double v) { return v; }
template <typename J>
inline auto RealPart(const J& jet) -> decltype(jet.a) {
  return jet.a;
}

class TargetTexture {
 public:
  // Throws vical::Error naming the target if it has no dark regions (it cannot be rendered so).
  explicit TargetTexture(const Target& target);

  // The black fraction of the box [x - hx, x + hx] x [y - hy, y + hy] (target frame, metres), in
  // [0, 1]; 0 outside the pattern. hx, hy > 0: numbers, or of the type of x and y (the box's
  // derivatives with respect to its half-widths too).
  template <typename T, typename H>
  T Darkness(const T& x, const T& y, const H& half_x, const H& half_y) const {
    const T hx(half_x), hy(half_y);
    const double xs = RealPart(x), ys = RealPart(y), hxs = RealPart(half_x), hys = RealPart(half_y);
    const double bx0 = xs - hxs, bx1 = xs + hxs, by0 = ys - hys, by1 = ys + hys;
    T covered(0.0);
    if (bx1 <= x0_ || by1 <= y0_ || bx0 >= x0_ + cols_ * cell_ || by0 >= y0_ + rows_ * cell_) return covered;
    const int c0 = Col(bx0), c1 = Col(bx1), r0 = Row(by0), r1 = Row(by1);
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c)
        for (const int k : cells_[r * cols_ + c]) {
          const Target::DarkRect& d = rects_[k];
          const double ix0 = std::max(bx0, d.x0), iy0 = std::max(by0, d.y0);
          if (ix0 >= std::min(bx1, d.x1) || iy0 >= std::min(by1, d.y1)) continue;
          // A rectangle is listed in every cell it touches: count it in the cell holding the lower
          // corner of its overlap with the box only.
          if (Col(ix0) != c || Row(iy0) != r) continue;
          const T ox = Min(x + hx, T(d.x1)) - Max(x - hx, T(d.x0));
          const T oy = Min(y + hy, T(d.y1)) - Max(y - hy, T(d.y0));
          covered += ox * oy;
        }
    return covered / (4.0 * hx * hy);
  }

  const std::vector<Target::DarkRect>& rects() const { return rects_; }
  // The pattern's extent (the dark regions' bounding box).
  double x_min() const { return x0_; }
  double y_min() const { return y0_; }
  double x_max() const { return x_max_; }
  double y_max() const { return y_max_; }

 private:
  template <typename T>
  static T Min(const T& a, const T& b) {
    return a < b ? a : b;
  }
  template <typename T>
  static T Max(const T& a, const T& b) {
    return a < b ? b : a;
  }
  int Col(double x) const { return std::clamp(static_cast<int>(std::floor((x - x0_) / cell_)), 0, cols_ - 1); }
  int Row(double y) const { return std::clamp(static_cast<int>(std::floor((y - y0_) / cell_)), 0, rows_ - 1); }

  std::vector<Target::DarkRect> rects_;
  double x0_ = 0, y0_ = 0, x_max_ = 0, y_max_ = 0, cell_ = 1;
  int cols_ = 1, rows_ = 1;
  std::vector<std::vector<int>> cells_;  // rows_ x cols_: the rectangles touching each cell
};

}  // namespace vical::direct

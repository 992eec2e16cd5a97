#include "plugins/camera_errors/direct/target_texture.h"

#include <limits>

#include "core/util/error.h"

namespace vical::direct {

TargetTexture::TargetTexture(const Target& target) : rects_(target.DarkRegions()) {
  if (rects_.empty())
    VICAL_THROW("target '" << target.name() << "' (" << target.Describe()
                           << ") is not made of black rectangles; the direct camera error renders checkerboards and "
                              "AprilGrids (Target::DarkRegions)");
  x0_ = y0_ = std::numeric_limits<double>::max();
  x_max_ = y_max_ = std::numeric_limits<double>::lowest();
  double smallest = std::numeric_limits<double>::max();
  for (const auto& r : rects_) {
    if (!(r.x1 > r.x0 && r.y1 > r.y0)) VICAL_THROW("target '" << target.name() << "': a dark region of no area");
    x0_ = std::min(x0_, r.x0), y0_ = std::min(y0_, r.y0);
    x_max_ = std::max(x_max_, r.x1), y_max_ = std::max(y_max_, r.y1);
    smallest = std::min({smallest, r.x1 - r.x0, r.y1 - r.y0});
  }
  // Cells as large as the smallest rectangle's side: a box of a few pixels' footprint visits a few.
  cell_ = smallest;
  cols_ = std::max(1, static_cast<int>(std::ceil((x_max_ - x0_) / cell_)));
  rows_ = std::max(1, static_cast<int>(std::ceil((y_max_ - y0_) / cell_)));
  cells_.assign(static_cast<size_t>(rows_) * cols_, {});
  for (int k = 0; k < static_cast<int>(rects_.size()); ++k) {
    const auto& d = rects_[k];
    for (int r = Row(d.y0); r <= Row(d.y1); ++r)
      for (int c = Col(d.x0); c <= Col(d.x1); ++c) cells_[r * cols_ + c].push_back(k);
  }
}

}  // namespace vical::direct

#include "plugins/targets/grid_targets.h"

#include <sstream>

#include "core/util/error.h"

namespace vical {

CheckerboardTarget::CheckerboardTarget(int rows, int cols, double row_spacing_m,
                                       double col_spacing_m)
    : rows_(rows), cols_(cols), row_spacing_m_(row_spacing_m), col_spacing_m_(col_spacing_m) {
  if (rows < 2 || cols < 2) VICAL_THROW("checkerboard: targetRows and targetCols must be >= 2");
  if (row_spacing_m <= 0 || col_spacing_m <= 0)
    VICAL_THROW("checkerboard: rowSpacingMeters and colSpacingMeters must be positive");
}

Eigen::Vector3d CheckerboardTarget::Point(int id) const {
  VICAL_CHECK(HasPoint(id));
  return {(id % cols_) * col_spacing_m_, (id / cols_) * row_spacing_m_, 0.0};
}

std::string CheckerboardTarget::Describe() const {
  std::ostringstream os;
  os << "checkerboard " << rows_ << "x" << cols_ << " corners, spacing " << row_spacing_m_ << " x "
     << col_spacing_m_ << " m";
  return os.str();
}

AprilGridTarget::AprilGridTarget(int tag_rows, int tag_cols, double tag_size_m, double tag_spacing)
    : tag_rows_(tag_rows), tag_cols_(tag_cols), tag_size_m_(tag_size_m), tag_spacing_(tag_spacing) {
  if (tag_rows < 1 || tag_cols < 1) VICAL_THROW("aprilgrid: tagRows and tagCols must be >= 1");
  if (tag_size_m <= 0) VICAL_THROW("aprilgrid: tagSize must be positive");
  if (tag_spacing < 0) VICAL_THROW("aprilgrid: tagSpacing must not be negative");
}

Eigen::Vector3d AprilGridTarget::Point(int id) const {
  VICAL_CHECK(HasPoint(id));
  const int c = id % point_cols(), r = id / point_cols();
  const double pitch = tag_size_m_ * (1.0 + tag_spacing_);
  return {(c / 2) * pitch + (c % 2) * tag_size_m_, (r / 2) * pitch + (r % 2) * tag_size_m_, 0.0};
}

std::array<int, 4> AprilGridTarget::TagCorners(int tag) const {
  const int r0 = 2 * (tag / tag_cols_), c0 = 2 * (tag % tag_cols_), n = point_cols();
  return {r0 * n + c0, r0 * n + c0 + 1, (r0 + 1) * n + c0 + 1, (r0 + 1) * n + c0};
}

std::string AprilGridTarget::Describe() const {
  std::ostringstream os;
  os << "aprilgrid " << tag_rows_ << "x" << tag_cols_ << " tags, tagSize " << tag_size_m_
     << " m, tagSpacing " << tag_spacing_;
  return os.str();
}

}  // namespace vical

#include "plugins/targets/grid_targets.h"

#include <cmath>
#include <mutex>
#include <sstream>
#include <vector>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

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

double CheckerboardTarget::Reflectance(double x, double y) const {
  const int a = static_cast<int>(std::floor(x / col_spacing_m_)), b = static_cast<int>(std::floor(y / row_spacing_m_));
  if (a < -1 || a > cols_ - 1 || b < -1 || b > rows_ - 1) return 1.0;
  return ((a + b) % 2 + 2) % 2 == 0 ? 0.0 : 1.0;
}

std::vector<Target::DarkRect> CheckerboardTarget::DarkRegions() const {
  std::vector<DarkRect> out;
  for (int b = -1; b <= rows_ - 1; ++b)
    for (int a = -1; a <= cols_ - 1; ++a)
      if (((a + b) % 2 + 2) % 2 == 0)
        out.push_back({a * col_spacing_m_, b * row_spacing_m_, (a + 1) * col_spacing_m_, (b + 1) * row_spacing_m_});
  return out;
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

namespace {

// The 6x6 data bits of every tag36h11 code, bits[id][row * 6 + col] (1 = white), in the tag image's
// own layout (libapriltag's bit positions).
const std::vector<std::array<uint8_t, 36>>& Tag36h11Bits() {
  static std::vector<std::array<uint8_t, 36>> bits;
  static std::once_flag once;
  std::call_once(once, [] {
    apriltag_family_t* f = tag36h11_create();
    bits.resize(f->ncodes);
    for (uint32_t id = 0; id < f->ncodes; ++id)
      for (uint32_t k = 0; k < f->nbits; ++k) {
        const int bx = static_cast<int>(f->bit_x[k]) - 1, by = static_cast<int>(f->bit_y[k]) - 1;  // 0..5
        bits[id][by * 6 + bx] = static_cast<uint8_t>((f->codes[id] >> (f->nbits - 1 - k)) & 1);
      }
    tag36h11_destroy(f);
  });
  return bits;
}

}  // namespace

double AprilGridTarget::Reflectance(double x, double y) const {
  const double s = tag_size_m_, pitch = s * (1.0 + tag_spacing_), gap = s * tag_spacing_;
  if (x < -gap || y < -gap || x > tag_cols_ * pitch || y > tag_rows_ * pitch) return 1.0;  // outside the grid
  const int c = static_cast<int>(std::floor(x / pitch)), r = static_cast<int>(std::floor(y / pitch));
  const double lx = x - c * pitch, ly = y - r * pitch;  // position within the pitch cell
  // Corner squares sit in the last `gap` of each pitch cell in both directions (and before the first).
  const bool in_gap_x = lx > s || x < 0, in_gap_y = ly > s || y < 0;
  if (in_gap_x && in_gap_y) return 0.0;
  if (in_gap_x || in_gap_y) return 1.0;
  if (c < 0 || r < 0 || c >= tag_cols_ || r >= tag_rows_) return 1.0;
  const int i = std::min(9, static_cast<int>(lx / (s / 10))), j = std::min(9, static_cast<int>(ly / (s / 10)));
  if (i < 2 || i > 7 || j < 2 || j > 7) return 0.0;  // two-bit black border
  // Target frame -> tag image: the printed tag's image rows run against the target's y axis.
  const int col = i - 2, row = 7 - j;
  return Tag36h11Bits()[r * tag_cols_ + c][row * 6 + col] ? 1.0 : 0.0;
}

std::vector<Target::DarkRect> AprilGridTarget::DarkRegions() const {
  const double s = tag_size_m_, pitch = s * (1.0 + tag_spacing_), cell = s / 10;
  std::vector<DarkRect> out;
  if (tag_spacing_ > 0)
    for (int r = -1; r < tag_rows_; ++r)
      for (int c = -1; c < tag_cols_; ++c) out.push_back({c * pitch + s, r * pitch + s, (c + 1) * pitch, (r + 1) * pitch});
  for (int r = 0; r < tag_rows_; ++r)
    for (int c = 0; c < tag_cols_; ++c) {
      const auto& bits = Tag36h11Bits()[r * tag_cols_ + c];
      for (int j = 0; j < 10; ++j) {
        // Cell (i, j) of the tag's 10 x 10, i along x, j along y, as Reflectance reads it.
        auto black = [&](int i) { return i < 2 || i > 7 || j < 2 || j > 7 || !bits[(7 - j) * 6 + (i - 2)]; };
        for (int i = 0; i < 10;) {
          if (!black(i)) {
            ++i;
            continue;
          }
          int end = i;
          while (end < 10 && black(end)) ++end;
          out.push_back({c * pitch + i * cell, r * pitch + j * cell, c * pitch + end * cell, r * pitch + (j + 1) * cell});
          i = end;
        }
      }
    }
  return out;
}

std::string AprilGridTarget::Describe() const {
  std::ostringstream os;
  os << "aprilgrid " << tag_rows_ << "x" << tag_cols_ << " tags, tagSize " << tag_size_m_
     << " m, tagSpacing " << tag_spacing_;
  return os.str();
}

}  // namespace vical

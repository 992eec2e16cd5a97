#pragma once
// The two planar targets of ../shared/formats.md, with Kalibr's point-id layout.
#include <array>

#include "core/sensors/target.h"

namespace vical {

// targetRows x targetCols inner corners; id = row*cols + col, p = (col*dx, row*dy, 0).
class CheckerboardTarget final : public Target {
 public:
  CheckerboardTarget(int rows, int cols, double row_spacing_m, double col_spacing_m);
  std::string name() const override { return "checkerboard"; }
  int point_rows() const override { return rows_; }
  int point_cols() const override { return cols_; }
  Eigen::Vector3d Point(int id) const override;
  std::string Describe() const override;
  // Squares of the board; the square diagonally outside corner 0 is black.
  double Reflectance(double x, double y) const override;
  std::vector<DarkRect> DarkRegions() const override;  // the black squares

 private:
  int rows_, cols_;
  double row_spacing_m_, col_spacing_m_;
};

// tagRows x tagCols tags: a 2*tagRows x 2*tagCols corner grid, id = r*(2*tagCols) + c,
// x = floor(c/2)*tagSize*(1+tagSpacing) + (c mod 2)*tagSize, y likewise from r.
class AprilGridTarget final : public Target {
 public:
  AprilGridTarget(int tag_rows, int tag_cols, double tag_size_m, double tag_spacing);
  std::string name() const override { return "aprilgrid"; }
  int point_rows() const override { return 2 * tag_rows_; }
  int point_cols() const override { return 2 * tag_cols_; }
  Eigen::Vector3d Point(int id) const override;
  std::string Describe() const override;
  int tag_rows() const { return tag_rows_; }
  int tag_cols() const { return tag_cols_; }
  double tag_spacing() const { return tag_spacing_; }
  // The four point ids of tag t (Kalibr's order: lower-left, lower-right, upper-right, upper-left).
  std::array<int, 4> TagCorners(int tag) const;
  // Kalibr's printed grid: tag36h11 codes with a two-bit black border, tag t at grid position
  // (t / tagCols, t mod tagCols), and black squares of side tagSpacing * tagSize at every tag corner.
  double Reflectance(double x, double y) const override;
  // The corner squares, and per tag each row's runs of black cells (border and data bits).
  std::vector<DarkRect> DarkRegions() const override;

 private:
  int tag_rows_, tag_cols_;
  double tag_size_m_, tag_spacing_;
};

}  // namespace vical

#pragma once
// A planar calibration target: the 3D position p_target of every point id, in the target frame
// (z = 0 on the board). Point ids follow ../shared/formats.md.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

namespace vical {

class Target {
 public:
  virtual ~Target() = default;
  virtual std::string name() const = 0;  // registry name: "checkerboard", "aprilgrid"
  // Rows and columns of the point grid.
  virtual int point_rows() const = 0;
  virtual int point_cols() const = 0;
  int num_points() const { return point_rows() * point_cols(); }
  bool HasPoint(int id) const { return id >= 0 && id < num_points(); }
  // Position of point `id` in the target frame. Precondition: HasPoint(id).
  virtual Eigen::Vector3d Point(int id) const = 0;
  // Human-readable geometry for summaries ("aprilgrid 6x6, tag 0.088 m, spacing 0.3").
  virtual std::string Describe() const = 0;
  // The printed pattern, for rendering: reflectance at target-frame position (x, y) [m], 0 black to
  // 1 white (white outside the pattern). Negative: this target cannot be rendered.
  virtual double Reflectance(double x, double y) const {
    (void)x;
    (void)y;
    return -1.0;
  }
  // The same pattern as disjoint axis-aligned rectangles of black (reflectance 0 inside, 1
  // elsewhere): what the direct camera error renders, box-filtered exactly over a pixel's footprint
  // (plugins/camera_errors/direct). Empty: the pattern is not made of rectangles (a dot grid), and
  // the direct error refuses the target.
  struct DarkRect {
    double x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // [m], x0 < x1, y0 < y1
  };
  virtual std::vector<DarkRect> DarkRegions() const { return {}; }
};

using TargetPtr = std::shared_ptr<const Target>;

}  // namespace vical

// An out-of-tree vical plugin: a target "example-dot-grid" (a rows x cols grid of dots with one
// spacing) and a command `vical dot-grid-points ROWS COLS SPACING` that prints its points,
// registered through the versioned entry point of core/pipeline/plugin_abi.h.
// Build it as a shared library against vical's headers and put it on a plugin path
// (VICAL_PLUGIN_PATH or the profile's plugins.path).
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "core/pipeline/plugin_abi.h"
#include "core/util/error.h"

namespace {

class DotGridTarget final : public vical::Target {
 public:
  DotGridTarget(int rows, int cols, double spacing) : rows_(rows), cols_(cols), spacing_(spacing) {
    if (rows < 2 || cols < 2 || !(spacing > 0)) VICAL_THROW("example-dot-grid: needs rows, cols >= 2, spacing > 0");
  }
  std::string name() const override { return "example-dot-grid"; }
  int point_rows() const override { return rows_; }
  int point_cols() const override { return cols_; }
  Eigen::Vector3d Point(int id) const override { return {(id % cols_) * spacing_, (id / cols_) * spacing_, 0.0}; }
  std::string Describe() const override {
    std::ostringstream os;
    os << "example-dot-grid " << rows_ << "x" << cols_ << ", spacing " << spacing_ << " m";
    return os.str();
  }

 private:
  int rows_, cols_;
  double spacing_;
};

// `vical dot-grid-points ROWS COLS SPACING`: id and target-frame position of every point.
int DotGridPoints(const vical::Args& a, vical::PluginRegistry&) {
  const std::vector<std::string>& args = a.positional;  // vical checked there are three
  const DotGridTarget grid(std::stoi(args[0]), std::stoi(args[1]), std::stod(args[2]));
  std::printf("# %s\n# id p_target_x p_target_y p_target_z [m]\n", grid.Describe().c_str());
  for (int id = 0; id < grid.num_points(); ++id) {
    const Eigen::Vector3d p = grid.Point(id);
    std::printf("%d %.6f %.6f %.6f\n", id, p.x(), p.y(), p.z());
  }
  return 0;
}

}  // namespace

extern "C" int vical_plugin_register(vical::PluginRegistry* registry, int api_version) {
  if (api_version != vical::kPluginApiVersion) return 1;
  registry->AddTarget("example-dot-grid", "example out-of-tree plugin: a grid of dots",
                      [](const vical::KalibrTarget& t) -> vical::TargetPtr {
                        return std::make_shared<DotGridTarget>(static_cast<int>(t.Get("rows")),
                                                               static_cast<int>(t.Get("cols")), t.Get("spacing"));
                      });
  registry->AddCommand({"dot-grid-points",
                        "example out-of-tree plugin: the points of an example-dot-grid",
                        {{"ROWS", "", "rows of dots", true},
                         {"COLS", "", "columns of dots", true},
                         {"SPACING", "", "distance between neighbouring dots [m]", true}},
                        "vical dot-grid-points 6 6 0.04",
                        false,
                        DotGridPoints});
  return 0;
}

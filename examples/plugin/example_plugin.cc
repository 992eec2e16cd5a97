// An out-of-tree vical plugin: a target "example-dot-grid" (a rows x cols grid of dots with one
// spacing), registered through the versioned entry point of core/pipeline/plugin_abi.h.
// Build it as a shared library against vical's headers and put it on a plugin path
// (VICAL_PLUGIN_PATH or the profile's plugins.path).
#include <sstream>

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

}  // namespace

extern "C" int vical_plugin_register(vical::PluginRegistry* registry, int api_version) {
  if (api_version != vical::kPluginApiVersion) return 1;
  registry->AddTarget("example-dot-grid", "example out-of-tree plugin: a grid of dots",
                      [](const vical::KalibrTarget& t) -> vical::TargetPtr {
                        return std::make_shared<DotGridTarget>(static_cast<int>(t.Get("rows")),
                                                               static_cast<int>(t.Get("cols")), t.Get("spacing"));
                      });
  return 0;
}

#pragma once
// Data source "kalibr-folder": the folder layout Kalibr's kalibr_bagcreater turns into a bag,
//   <folder>/imu0.csv            timestamp [ns],omega_x,omega_y,omega_z [rad/s],alpha_x,alpha_y,alpha_z [m/s^2]
//   <folder>/camN/<t_ns>.png     one image per frame, named by its timestamp in nanoseconds
// with Kalibr's camchain.yaml, imu.yaml and target.yaml at the folder's top unless the profile
// names them (data.camchain, data.imu, data.target). Images are detected as for "asl".
#include "core/data/data_source.h"
#include "core/pipeline/registry.h"

namespace vical {

class KalibrFolderDataSource final : public DataSource {
 public:
  explicit KalibrFolderDataSource(const PluginRegistry* registry) : registry_(registry) {}
  std::string name() const override { return "kalibr-folder"; }
  Dataset Load(const DataSourceRequest& request) const override;

 private:
  const PluginRegistry* registry_;
};

}  // namespace vical

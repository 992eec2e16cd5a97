#include "fuzz/harnesses/registry.h"

#include "core/io/kalibr_yaml.h"
#include "fuzz/harness.h"
#include "plugins/all_plugins.h"

namespace vical::fuzz {

const PluginRegistry& FuzzRegistry() {
  static PluginRegistry registry;
  static const bool registered = (RegisterAllPlugins(&registry), true);
  (void)registered;
  return registry;
}

const TargetPtr& FuzzAprilgrid() {
  static const TargetPtr target = FuzzRegistry().CreateTarget(ReadKalibrTarget(WriteScratch("fixed/target.yaml", kAprilgridYaml)));
  return target;
}

void WriteKalibrFiles(const std::string& dir) {
  WriteScratch(dir + "/camchain.yaml", kCamchainYaml);
  WriteScratch(dir + "/imu.yaml", kImuYaml);
  WriteScratch(dir + "/target.yaml", kAprilgridYaml);
}

}  // namespace vical::fuzz

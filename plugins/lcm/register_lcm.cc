#include "plugins/lcm/register_lcm.h"

#include "plugins/lcm/lcm_commands.h"
#include "plugins/lcm/lcm_log_source.h"

namespace vical {

void RegisterLcmPlugins(PluginRegistry* r) {
  r->AddDataSource("lcm-log", "LCM log of vical_lcm messages (imu_t, image_t, corners_t), as vical ingest records",
                   [r] { return std::make_unique<LcmLogDataSource>(r); });
  RegisterLcmCommands(r);
}

}  // namespace vical

#include "plugins/all_plugins.h"

#include "plugins/register_builtins.h"
#ifdef VICAL_HAVE_LCM
#include "plugins/lcm/register_lcm.h"
#endif

namespace vical {

void RegisterAllPlugins(PluginRegistry* registry) {
  RegisterBuiltinPlugins(registry);
#ifdef VICAL_HAVE_LCM
  RegisterLcmPlugins(registry);
#endif
}

}  // namespace vical

#pragma once
// Registers the LCM plugins (data source "lcm-log") with a registry; the app calls it when vical
// is built with LCM.
#include "core/pipeline/registry.h"

namespace vical {
void RegisterLcmPlugins(PluginRegistry* registry);
}  // namespace vical

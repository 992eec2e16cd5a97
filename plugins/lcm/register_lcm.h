#pragma once
// Registers the LCM plugins (data source "lcm-log"; commands ingest, publish, log-info) with a
// registry; RegisterAllPlugins (plugins/all_plugins.h) calls it when vical is built with LCM.
#include "core/pipeline/registry.h"

namespace vical {
void RegisterLcmPlugins(PluginRegistry* registry);
}  // namespace vical

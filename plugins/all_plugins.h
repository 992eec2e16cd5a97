#pragma once
// The plugins layer's one entry point for an application: every plugin this build of vical has.
#include "core/pipeline/registry.h"

namespace vical {
// The built-in plugins (RegisterBuiltinPlugins) and, when vical is built with LCM, the LCM plugin's
// (RegisterLcmPlugins). Never called from static initialisers.
void RegisterAllPlugins(PluginRegistry* registry);
}  // namespace vical

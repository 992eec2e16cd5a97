#pragma once
#include "core/pipeline/registry.h"

namespace vical {
// Registers every built-in plugin. Called by main() and by tests; never by static initialisers.
void RegisterBuiltinPlugins(PluginRegistry* registry);
}  // namespace vical

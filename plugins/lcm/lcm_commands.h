#pragma once
// The LCM plugin's commands: `vical ingest`, `vical publish`, `vical log-info`.
#include "core/pipeline/registry.h"

namespace vical {
void RegisterLcmCommands(PluginRegistry* registry);
}  // namespace vical

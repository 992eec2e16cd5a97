#pragma once
// `vical batch`: the datasets of a manifest (core/pipeline/batch.h), each in its own process.
#include "core/cli/command_line.h"
#include "core/pipeline/registry.h"

namespace vical {

// Exit code of a batch that ran every dataset but some failed (each recorded in its status.json).
constexpr int kExitBatchFailures = 4;

void RegisterBatchCommand(PluginRegistry* registry);

}  // namespace vical

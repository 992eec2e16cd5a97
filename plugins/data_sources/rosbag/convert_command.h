#pragma once
// `vical convert`: an ASL folder with images written as a ROS1 bag (registered with the rosbag
// source, so a vical built without librosbag-storage has no such command).
#include "core/pipeline/registry.h"

namespace vical {
void RegisterConvertCommand(PluginRegistry* registry);
}  // namespace vical

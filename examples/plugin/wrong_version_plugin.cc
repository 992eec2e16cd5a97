// A plugin built for another API version: it must be refused with a clear message.
#include "core/pipeline/plugin_abi.h"

extern "C" int vical_plugin_register(vical::PluginRegistry*, int api_version) {
  return api_version == vical::kPluginApiVersion + 1 ? 0 : 1;
}

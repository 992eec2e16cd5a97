#include "core/pipeline/plugin_abi.h"

#include <dlfcn.h>

#include <algorithm>
#include <filesystem>
#include <sstream>

#include "core/util/error.h"

namespace vical {

void LoadPluginLibrary(const std::string& path, PluginRegistry* registry) {
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) VICAL_THROW("plugin " << path << ": cannot load: " << dlerror());
  auto entry = reinterpret_cast<PluginEntryPoint>(dlsym(handle, kPluginEntryPoint));
  if (!entry) {
    dlclose(handle);
    VICAL_THROW("plugin " << path << ": no entry point '" << kPluginEntryPoint
                          << "' (is it a vical plugin?)");
  }
  registry->set_current_origin(path);
  int rc = 0;
  try {
    rc = entry(registry, kPluginApiVersion);  // a registration the registry refuses throws, naming `path`
  } catch (...) {
    registry->set_current_origin("built-in");
    throw;
  }
  registry->set_current_origin("built-in");
  if (rc != 0)
    VICAL_THROW("plugin " << path << ": refused plugin API version " << kPluginApiVersion
                          << " (returned " << rc << "); rebuild it against this vical");
  // The handle stays open for the life of the process: registered factories point into it.
}

std::vector<std::string> LoadPluginPath(const std::string& plugin_path, PluginRegistry* registry) {
  std::vector<std::string> loaded;
  std::stringstream ss(plugin_path);
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) VICAL_THROW("plugin path entry '" << dir << "' is not a directory");
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      if (e.is_regular_file() && name.rfind("lib", 0) == 0 && e.path().extension() == ".so")
        files.push_back(e.path().string());
    }
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      LoadPluginLibrary(f, registry);
      loaded.push_back(f);
    }
  }
  return loaded;
}

}  // namespace vical

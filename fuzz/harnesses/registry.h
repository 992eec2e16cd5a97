#pragma once
// What the harnesses share: one plugin registry with every plugin of the build, and a 6x6
// AprilGrid, made once per process.
#include "core/pipeline/registry.h"

namespace vical::fuzz {

const PluginRegistry& FuzzRegistry();
const TargetPtr& FuzzAprilgrid();
// The Kalibr files of kCamchainYaml, kImuYaml and kAprilgridYaml written into `dir`.
void WriteKalibrFiles(const std::string& dir);

}  // namespace vical::fuzz

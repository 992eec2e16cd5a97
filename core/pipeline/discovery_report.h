#pragma once
// The discovery report: discovery.json and the engineer's account in discovery.txt, written from a
// DiscoveryResult (the run itself is in discovery.h).
#include <string>

#include "core/pipeline/discovery.h"

namespace vical {

// discovery.json as in ../shared/formats.md.
void WriteDiscoveryJson(const DiscoveryResult& result, const std::string& path);
// An engineer's account of the run: what was found, in which order, the evidence, the gain.
std::string FormatDiscoverySummary(const DiscoveryResult& result);

}  // namespace vical

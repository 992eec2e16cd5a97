#pragma once
// vical's version and the git commit it was built from (app/version.cc.in, filled in at build
// time by cmake/VersionInfo.cmake).
namespace vical {
extern const char* const kVicalVersion;  // the CMake project's VERSION
extern const char* const kVicalCommit;   // short hash, "-dirty" with uncommitted changes; "unknown" outside git
}  // namespace vical

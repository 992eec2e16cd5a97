#pragma once
// The fuzz harnesses: one function per reader, each taking arbitrary bytes as the content of the
// file (or message) it reads. Built two ways (fuzz/CMakeLists.txt):
//  - with VICAL_FUZZ=ON (clang, libFuzzer, AddressSanitizer, UndefinedBehaviorSanitizer): one
//    executable per harness, fuzz_<name>, driven by scripts/fuzz.sh;
//  - in every build: vical_fuzz_replay, which runs a harness over files (the seeds and the inputs
//    of defects found, fuzz/seeds/<name>/ and fuzz/regressions/<name>/), as CTest tests.
//
// The oracle, beyond the sanitizers: a reader given bad input either succeeds or throws
// vical::Error whose message names the file it read. Any other exception escaping, a VICAL_CHECK
// failing (a programmer's assertion reached by input) or an error that does not say which file is
// a defect, reported with Defect(), which aborts so that libFuzzer keeps the input.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace vical::fuzz {

using HarnessFn = void (*)(const uint8_t* data, size_t size);

struct Harness {
  const char* name;
  const char* what;  // the reader it exercises, for --list
  HarnessFn run;
};

// Every harness of this build (the LCM and rosbag ones only where those are built).
const std::vector<Harness>& Harnesses();
const Harness* FindHarness(const std::string& name);

// A folder of this process for the harnesses' input files (in /dev/shm where available: the
// harnesses write one file per execution).
const std::filesystem::path& ScratchDir();

// Writes `data` to ScratchDir()/name and returns the path.
std::string WriteScratch(const std::string& name, const uint8_t* data, size_t size);
std::string WriteScratch(const std::string& name, const std::string& text);

// Prints what went wrong and aborts (libFuzzer saves the input as a crash).
[[noreturn]] void Defect(const std::string& what);

// Runs `read`; returns true when it succeeded, false when it threw vical::Error naming one of
// `paths` (a clean refusal). Any other outcome is a Defect.
bool ExpectCleanError(const std::function<void()>& read, const std::vector<std::string>& paths);

// Valid Kalibr files for a harness that fuzzes one file of a set (a 752x480 pinhole-radtan camera,
// the ADIS16448's noise, a 6x6 AprilGrid).
extern const char* const kCamchainYaml;
extern const char* const kImuYaml;
extern const char* const kAprilgridYaml;

}  // namespace vical::fuzz

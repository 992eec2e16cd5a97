#pragma once
// Child processes: a program started with its arguments (no shell: paths are passed as they are),
// its stdout and stderr into a file, and its exit status as a shell reports it.
#include <sys/types.h>

#include <string>
#include <vector>

namespace vical {

// Starts argv[0] (a path) with `argv`, stdout and stderr into `output_path`; its pid. Throws
// vical::Error when it cannot fork. A program that cannot be executed exits with 127.
pid_t StartProgram(const std::vector<std::string>& argv, const std::string& output_path);

// The exit status of a finished child from waitpid's status: its exit code, or 128 + the signal
// that ended it.
int ExitStatus(int wait_status);

// StartProgram, then waits for it; its exit status.
int RunProgram(const std::vector<std::string>& argv, const std::string& output_path);

}  // namespace vical

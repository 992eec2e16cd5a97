// vical: the headless runner. Its commands come from the plugin registry (app/commands.cc
// registers the built-in ones, plugins add theirs); `vical --help` lists them.
#include <csignal>
#include <cstdio>
#include <string>
#include <vector>

#include "app/commands.h"
#include "core/util/error.h"
#include "core/util/memory.h"

// Ctrl-C asks the run to stop at its next checkpoint (nothing is written); a second Ctrl-C ends
// the process at once.
extern "C" void OnInterrupt(int) {
  vical::RequestStop();
  std::signal(SIGINT, SIG_DFL);
}

int main(int argc, char** argv) {
  std::signal(SIGINT, OnInterrupt);
  vical::ReturnLargeBlocksToTheSystem();
  const std::vector<std::string> args(argv + 1, argv + argc);
  const std::string cmd = args.empty() ? "" : args[0];
  try {
    return vical::RunCommandLine(args);
  } catch (const vical::Stopped& e) {
    std::fprintf(stderr, "\nvical %s: %s; no results were written\n", cmd.c_str(), e.what());
    return vical::kExitStopped;
  } catch (const vical::Error& e) {
    std::fprintf(stderr, "vical %s: error: %s\n", cmd.c_str(), e.what());
    return 1;
  } catch (const std::exception& e) {
    // From a library underneath (a bag reader, a decoder): still a message, not an abort.
    std::fprintf(stderr, "vical %s: error: %s\n", cmd.c_str(), e.what());
    return 1;
  }
}

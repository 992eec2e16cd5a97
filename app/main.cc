// vical: the headless runner. The commands and their options are listed by Usage() below
// (`vical --help`), which the README's command list follows; each is implemented in
// app/commands.cc (app/lcm_commands.cc for ingest, publish and log-info).
#include <csignal>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "app/commands.h"
#include "core/util/error.h"

namespace {

void Usage() {
  std::fprintf(stderr,
               "usage: vical <command> [options]\n"
               "commands:\n"
               "  calibrate --data DIR|BAG --out DIR [--profile FILE] [--source NAME] [--redetect] [--quiet]\n"
               "  simulate  --scenario FILE --out DIR [--trial N] [--duration S]\n"
               "  study     --scenario FILE --trials N [--out DIR] [--profile FILE] [--models a,b,c]\n"
               "            [--discover [--expect effect,...] [--scales 1,0.5,...] [--alpha A]]\n"
               "  compare   --data DIR --out DIR [--models basic,intrinsic,size-effect] [--profile FILE]\n"
               "  discover  --data DIR --out DIR [--profile FILE] [--alpha 0.01] [--candidates a,b]\n"
               "  detect    --data DIR|BAG --out DIR [--profile FILE] [--overlays N] [--video]\n"
               "  convert   --data ASL_DIR --to-bag FILE.bag [--encoding mono8|mono16|rgb8|bgr8|png|jpeg]\n"
#ifdef VICAL_HAVE_LCM
               "  ingest    --profile FILE --out DIR [--url URL] [--duration S]   live LCM ingest, then calibrate\n"
               "  publish   --data ASL_DIR (--url URL [--speed X] | --to-log FILE) [--encoding mono8|png]\n"
               "  log-info  FILE.lcmlog\n"
#endif
               "  plugins   [--plugin-path DIRS]\n"
               "  profile check FILE\n");
}

}  // namespace

// Ctrl-C asks the run to stop at its next checkpoint (nothing is written); a second Ctrl-C ends
// the process at once.
extern "C" void OnInterrupt(int) {
  vical::RequestStop();
  std::signal(SIGINT, SIG_DFL);
}

int main(int argc, char** argv) {
  std::signal(SIGINT, OnInterrupt);
  if (argc < 2) {
    Usage();
    return 2;
  }
  const std::string cmd = argv[1];
  std::vector<std::string> args(argv + 2, argv + argc);
  try {
    if (cmd == "calibrate") return vical::CmdCalibrate(args);
    if (cmd == "simulate") return vical::CmdSimulate(args);
    if (cmd == "study") return vical::CmdStudy(args);
    if (cmd == "compare") return vical::CmdCompare(args);
    if (cmd == "discover") return vical::CmdDiscover(args);
    if (cmd == "plugins") return vical::CmdPlugins(args);
    if (cmd == "detect") return vical::CmdDetect(args);
    if (cmd == "convert") return vical::CmdConvert(args);
#ifdef VICAL_HAVE_LCM
    if (cmd == "ingest") return vical::CmdIngest(args);
    if (cmd == "publish") return vical::CmdPublish(args);
    if (cmd == "log-info") return vical::CmdLogInfo(args);
#endif
    if (cmd == "profile") return vical::CmdProfile(args);
    if (cmd == "--help" || cmd == "-h" || cmd == "help") {
      Usage();
      return 0;
    }
    std::fprintf(stderr, "vical: unknown command '%s'\n", cmd.c_str());
    Usage();
    return 2;
  } catch (const vical::Stopped& e) {
    std::fprintf(stderr, "\nvical %s: %s; no results were written\n", cmd.c_str(), e.what());
    return 130;  // as a shell reports a command ended by SIGINT
  } catch (const vical::Error& e) {
    std::fprintf(stderr, "vical %s: error: %s\n", cmd.c_str(), e.what());
    return 1;
  } catch (const std::exception& e) {
    // From a library underneath (a bag reader, a decoder): still a message, not an abort.
    std::fprintf(stderr, "vical %s: error: %s\n", cmd.c_str(), e.what());
    return 1;
  }
}

#include "core/util/memory.h"

#include <cstdio>
#include <cstring>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace vical {
namespace {
double ReadStatusKb(const char* key) {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return 0;
  char line[256];
  double kb = 0;
  const size_t n = std::strlen(key);
  while (std::fgets(line, sizeof line, f)) {
    if (std::strncmp(line, key, n) == 0) {
      std::sscanf(line + n, "%lf", &kb);
      break;
    }
  }
  std::fclose(f);
  return kb;
}
}  // namespace

double PeakResidentMiB() { return ReadStatusKb("VmHWM:") / 1024.0; }
double CurrentResidentMiB() { return ReadStatusKb("VmRSS:") / 1024.0; }

bool ResetPeakResident() {
  FILE* f = std::fopen("/proc/self/clear_refs", "w");
  if (!f) return false;
  const bool ok = std::fputs("5", f) >= 0;
  return std::fclose(f) == 0 && ok;
}

bool ReturnLargeBlocksToTheSystem() {
#if defined(__GLIBC__)
  return mallopt(M_MMAP_THRESHOLD, 1 << 20) == 1;
#else
  return false;
#endif
}

}  // namespace vical

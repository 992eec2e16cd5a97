// The libFuzzer entry point of one harness (VICAL_FUZZ_HARNESS names it; one executable each).
#include <cstdio>
#include <cstdlib>

#include "fuzz/harness.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const vical::fuzz::Harness* harness = [] {
    const vical::fuzz::Harness* h = vical::fuzz::FindHarness(VICAL_FUZZ_HARNESS);
    if (!h) {
      std::fprintf(stderr, "no harness '%s' in this build\n", VICAL_FUZZ_HARNESS);
      std::abort();
    }
    return h;
  }();
  harness->run(data, size);
  return 0;
}

#include "core/util/error.h"

#include <cstdio>
#include <cstdlib>

namespace vical::internal {

void CheckFailed(const char* expr, const char* file, int line, const std::string& msg) {
  std::fprintf(stderr, "vical: internal check failed: %s at %s:%d %s\n", expr, file, line,
               msg.c_str());
  std::abort();
}

}  // namespace vical::internal

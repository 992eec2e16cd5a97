#pragma once
// Two error channels (design guide, point 13):
//  - programmer errors: VICAL_CHECK, which aborts with file and line;
//  - user and data errors: vical::Error, a typed exception whose message names the file, line,
//    key or cause. Library code throws Error and never calls exit() on user errors.
#include <sstream>
#include <stdexcept>
#include <string>

namespace vical {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// The run was stopped on request (see StopCheck in core/util/progress.h): not a failure.
class Stopped : public Error {
 public:
  explicit Stopped(const std::string& where) : Error("stopped on request " + where) {}
};

namespace internal {
[[noreturn]] void CheckFailed(const char* expr, const char* file, int line, const std::string& msg);
}  // namespace internal

}  // namespace vical

#define VICAL_CHECK(expr)                                                         \
  do {                                                                            \
    if (!(expr)) ::vical::internal::CheckFailed(#expr, __FILE__, __LINE__, ""); \
  } while (0)

#define VICAL_CHECK_MSG(expr, msg)                                                        \
  do {                                                                                    \
    if (!(expr)) {                                                                        \
      std::ostringstream vical_check_os_;                                                 \
      vical_check_os_ << msg;                                                             \
      ::vical::internal::CheckFailed(#expr, __FILE__, __LINE__, vical_check_os_.str()); \
    }                                                                                     \
  } while (0)

// Throws vical::Error with a streamed message: VICAL_THROW("file " << path << ": bad value").
#define VICAL_THROW(msg)                 \
  do {                                   \
    std::ostringstream vical_throw_os_;  \
    vical_throw_os_ << msg;              \
    throw ::vical::Error(vical_throw_os_.str()); \
  } while (0)

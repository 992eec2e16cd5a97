#include "core/util/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "core/util/error.h"

namespace vical {

void WriteFileAtomically(const std::string& path, const std::string& contents) {
  // Unique per process and call: concurrent writers (threads of a study) never share a temporary.
  static std::atomic<unsigned> counter{0};
  const std::string tmp = path + ".tmp." + std::to_string(getpid()) + "." + std::to_string(counter++);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) VICAL_THROW(path << ": cannot write file (" << std::strerror(errno) << ")");
  size_t done = 0;
  bool ok = true;
  while (ok && done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) ok = false;
    else done += static_cast<size_t>(n);
  }
  const int err = ok ? 0 : errno;
  // fsync before the rename: after a power loss the name must not point at an empty file.
  const bool synced = ok && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok || !synced || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = err ? err : errno;
    std::remove(tmp.c_str());
    VICAL_THROW(path << ": cannot write file (" << std::strerror(e) << ")");
  }
}

}  // namespace vical

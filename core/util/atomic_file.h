#pragma once
// Result files written atomically: a reader, or the next run after a killed one, finds the old file
// or the complete new one, never a part of it.
#include <string>

namespace vical {

// Writes `contents` to a temporary file beside `path` (same folder, so the same file system),
// flushes it to the disk, then renames it over `path` (atomic on POSIX file systems). Throws
// vical::Error naming `path` if any step fails; the temporary file is then removed.
void WriteFileAtomically(const std::string& path, const std::string& contents);

}  // namespace vical

// WriteFileAtomically: the file holds the old contents or the new, a failure is named and leaves
// neither a partial file nor a temporary behind.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int FilesIn(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file() ? 1 : 0;
  return n;
}

TEST(AtomicFile, WritesAndReplacesWholeFiles) {
  testing::TempDir tmp;
  const fs::path f = tmp.path() / "results.json";
  WriteFileAtomically(f.string(), "{\"a\": 1}\n");
  EXPECT_EQ(Read(f), "{\"a\": 1}\n");
  const std::string big(3 << 20, 'x');  // more than one write() may take
  WriteFileAtomically(f.string(), big);
  EXPECT_EQ(Read(f), big);
  WriteFileAtomically(f.string(), "");
  EXPECT_EQ(Read(f), "");
  EXPECT_EQ(FilesIn(tmp.path()), 1);  // no temporary left
}

TEST(AtomicFile, FailuresAreNamedAndLeaveNothingBehind) {
  testing::TempDir tmp;
  try {
    WriteFileAtomically((tmp.path() / "missing" / "results.json").string(), "x");
    FAIL() << "wrote into a folder that does not exist";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing/results.json: cannot write file"));
  }
  // The target is a folder: the rename fails, the folder stays, the temporary is removed.
  const fs::path dir = tmp.path() / "results.json";
  fs::create_directories(dir / "inside");
  EXPECT_THROW(WriteFileAtomically(dir.string(), "x"), Error);
  EXPECT_TRUE(fs::is_directory(dir / "inside"));
  EXPECT_EQ(FilesIn(tmp.path()), 0);
}

}  // namespace
}  // namespace vical

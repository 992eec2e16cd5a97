// vical_fuzz_replay HARNESS PATH...: runs a fuzz harness over files, and over every file in the
// folders given (absent folders are skipped), as CTest does over the seeds and the inputs of
// defects found. Exit 0 when every input passes; a defect aborts with the harness's message.
//   vical_fuzz_replay --list   the harnesses of this build
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz/harness.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "--list") {
    for (const auto& h : vical::fuzz::Harnesses()) std::printf("%-20s %s\n", h.name, h.what);
    return 0;
  }
  if (argc < 2) {
    std::fprintf(stderr, "usage: vical_fuzz_replay HARNESS [FILE|DIR]...  |  vical_fuzz_replay --list\n");
    return 2;
  }
  const vical::fuzz::Harness* h = vical::fuzz::FindHarness(argv[1]);
  if (!h) {
    std::fprintf(stderr, "unknown harness '%s'; known:", argv[1]);
    for (const auto& k : vical::fuzz::Harnesses()) std::fprintf(stderr, " %s", k.name);
    std::fprintf(stderr, "\n");
    return 2;
  }
  std::vector<fs::path> inputs;
  for (int i = 2; i < argc; ++i) {
    const fs::path p(argv[i]);
    if (fs::is_directory(p)) {
      for (const auto& e : fs::recursive_directory_iterator(p))
        if (e.is_regular_file() && e.path().filename().string()[0] != '.') inputs.push_back(e.path());
    } else if (fs::is_regular_file(p)) {
      inputs.push_back(p);
    }
  }
  std::sort(inputs.begin(), inputs.end());
  for (const fs::path& p : inputs) {
    std::ifstream in(p, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::fprintf(stderr, "%s: %s (%zu bytes)\n", h->name, p.string().c_str(), bytes.size());
    h->run(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  }
  std::printf("%s: %zu inputs, no defect\n", h->name, inputs.size());
  return 0;
}

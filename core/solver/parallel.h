#pragma once
// Static multi-threading over factor ranges for the solver's own evaluations (internal to
// core/solver).
#include <algorithm>
#include <thread>
#include <vector>

namespace vical {

// Runs work(t, begin, end) on T threads over chunks of `count` items, chunk c on thread c % T: a
// static split, so that per-thread sums are deterministic, interleaved, so that the factor kinds
// (stored one kind after another, at different costs) spread evenly.
template <typename Work>
inline void ParallelRanges(size_t count, int T, const Work& work) {
  constexpr size_t kChunk = 256;
  auto run = [&](int t) {
    for (size_t begin = t * kChunk; begin < count; begin += T * kChunk) work(t, begin, std::min(count, begin + kChunk));
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < T; ++t) workers.emplace_back(run, t);
  run(0);
  for (auto& w : workers) w.join();
}

inline int ThreadsFor(size_t count, int num_threads) { return std::max(1, std::min<int>(num_threads, static_cast<int>(count))); }

}  // namespace vical

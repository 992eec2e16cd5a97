#pragma once
// Time is int64 nanoseconds (`t_ns`, `dt_ns`) everywhere outside residuals; seconds (double)
// appear only inside residual evaluation and in user-facing output.
#include <cmath>
#include <cstdint>

namespace vical {

constexpr int64_t kNanosPerSecond = 1'000'000'000;

inline double NsToSeconds(int64_t dt_ns) { return static_cast<double>(dt_ns) * 1e-9; }
inline int64_t SecondsToNs(double dt_s) { return static_cast<int64_t>(std::llround(dt_s * 1e9)); }

}  // namespace vical

#include "core/data/clock_runs.h"

#include <algorithm>
#include <cstdio>

#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

namespace {
// Stamps come from files and messages and may be anywhere in int64_t: differences and sums of them
// are taken in 128 bits (or as doubles, for seconds), never overflowing.
using Wide = __int128;
double SecondsBetween(int64_t from_ns, int64_t to_ns) {
  return (static_cast<double>(to_ns) - static_cast<double>(from_ns)) * 1e-9;
}
}  // namespace

double ClockRun::duration_s() const { return SecondsBetween(first_ns, last_ns); }

std::vector<ClockRun> SplitAtBackwardSteps(const std::vector<int64_t>& t, const std::vector<int>& lines,
                                           int64_t tolerance_ns, int confirm) {
  VICAL_CHECK(lines.empty() || lines.size() == t.size());
  VICAL_CHECK(tolerance_ns >= 0 && confirm >= 0);
  std::vector<ClockRun> runs;
  auto jumps_at = [&](size_t i) {
    const int64_t latest = runs.back().last_ns;
    if (!(static_cast<Wide>(t[i]) < static_cast<Wide>(latest) - tolerance_ns)) return false;
    for (size_t k = i + 1; k < t.size() && k <= i + static_cast<size_t>(confirm); ++k)
      if (!(t[k] < latest)) return false;
    return true;
  };
  for (size_t i = 0; i < t.size(); ++i) {
    if (i == 0 || jumps_at(i)) {
      if (!runs.empty()) runs.back().end = i;
      ClockRun r;
      r.begin = i;
      r.first_ns = r.last_ns = t[i];
      r.first_line = lines.empty() ? 0 : lines[i];
      runs.push_back(r);
    }
    runs.back().first_ns = std::min(runs.back().first_ns, t[i]);
    runs.back().last_ns = std::max(runs.back().last_ns, t[i]);
  }
  if (!runs.empty()) runs.back().end = t.size();
  return runs;
}

std::vector<ClockRun> SplitMessageStream(const std::vector<int64_t>& t, const std::string& where) {
  std::vector<ClockRun> runs = SplitAtBackwardSteps(t, {}, kMessageClockJumpNs, kMessageClockJumpConfirm);
  if (runs.size() > kMaxClockRuns)
    VICAL_THROW(where << ": the stamps step back by more than " << NsToSeconds(kMessageClockJumpNs) << " s "
                      << runs.size() - 1 << " times (message " << runs[1].begin << " first): not a clock that "
                      << "jumped (at most " << kMaxClockRuns - 1 << " times); the stamps are not in time order");
  return runs;
}

namespace {

Wide Overlap(const ClockRun& a, const ClockRun& b, int64_t b_shift) {
  const Wide lo = std::max<Wide>(a.first_ns, static_cast<Wide>(b.first_ns) + b_shift);
  const Wide hi = std::min<Wide>(a.last_ns, static_cast<Wide>(b.last_ns) + b_shift);
  return std::max<Wide>(0, hi - lo);
}

size_t BestOverlap(const ClockRun& imu, const std::vector<ClockRun>& runs, int64_t shift) {
  size_t best = 0;
  for (size_t j = 1; j < runs.size(); ++j)
    if (Overlap(imu, runs[j], shift) > Overlap(imu, runs[best], shift)) best = j;
  return best;
}

std::string Describe(const ClockRun& r) {
  char buf[160];
  if (r.first_line > 0)
    std::snprintf(buf, sizeof buf, "from line %d, stamps %lld to %lld ns (%.2f s)", r.first_line,
                  static_cast<long long>(r.first_ns), static_cast<long long>(r.last_ns), r.duration_s());
  else
    std::snprintf(buf, sizeof buf, "stamps %lld to %lld ns (%.2f s)", static_cast<long long>(r.first_ns),
                  static_cast<long long>(r.last_ns), r.duration_s());
  return buf;
}

std::string Note(const std::string& where, const std::vector<ClockRun>& runs, size_t kept) {
  std::string steps, left_out;
  for (size_t j = 1; j < runs.size(); ++j) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s%.6g s at %s%d", steps.empty() ? "" : ", ",
                  SecondsBetween(runs[j].first_ns, runs[j - 1].last_ns), runs[j].first_line > 0 ? "line " : "message ",
                  runs[j].first_line > 0 ? runs[j].first_line : static_cast<int>(runs[j].begin));
    steps += buf;
  }
  for (size_t j = 0; j < runs.size(); ++j)
    if (j != kept) left_out += (left_out.empty() ? "" : "; ") + Describe(runs[j]);
  return where + ": the timestamps step back (by " + steps + "): the clock jumped, and the parts before and after " +
         "overlap in time. Kept: the part " + Describe(runs[kept]) + ". Not used: " + left_out;
}

}  // namespace

ClockRunChoice ChooseClockRuns(const std::vector<ClockRun>& imu, const std::string& imu_where,
                               const std::vector<std::vector<ClockRun>>& cameras,
                               const std::vector<std::string>& camera_where,
                               const std::vector<int64_t>& camera_shift_ns) {
  VICAL_CHECK(!imu.empty() && cameras.size() == camera_where.size() && cameras.size() == camera_shift_ns.size());
  ClockRunChoice c;
  Wide best_score = -1;
  for (size_t i = 0; i < imu.size(); ++i) {
    Wide score = 0;
    for (size_t k = 0; k < cameras.size(); ++k)
      if (!cameras[k].empty()) score += Overlap(imu[i], cameras[k][BestOverlap(imu[i], cameras[k], camera_shift_ns[k])], camera_shift_ns[k]);
    // Ties (no camera overlaps at all, say) go to the longer run.
    if (score > best_score || (score == best_score && imu[i].duration_s() > imu[c.imu].duration_s())) {
      best_score = score;
      c.imu = i;
    }
  }
  if (imu.size() > 1) c.notes.push_back(Note(imu_where, imu, c.imu));
  for (size_t k = 0; k < cameras.size(); ++k) {
    c.cameras.push_back(cameras[k].empty() ? 0 : BestOverlap(imu[c.imu], cameras[k], camera_shift_ns[k]));
    if (cameras[k].size() > 1) c.notes.push_back(Note(camera_where[k], cameras[k], c.cameras.back()));
  }
  return c;
}

}  // namespace vical

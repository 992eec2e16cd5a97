#include "plugins/lcm/channel_monitor.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>

namespace vical {

ChannelStats& ChannelMonitor::Stats(const std::string& channel) {
  ChannelStats& s = stats_[channel];
  s.channel = channel;
  return s;
}

ChannelMonitor::Verdict ChannelMonitor::CheckSize(const std::string& channel, size_t bytes) {
  ChannelStats& s = Stats(channel);
  ++s.received;
  if (bytes > max_bytes_) {
    ++s.oversized;
    return Verdict::kOversized;
  }
  return Verdict::kAccept;
}

void ChannelMonitor::Malformed(const std::string& channel) { ++Stats(channel).malformed; }

ChannelMonitor::Verdict ChannelMonitor::Check(const std::string& channel, int64_t t_ns, int64_t seq) {
  ChannelStats& s = Stats(channel);
  State& st = state_[channel];
  if (st.any) {
    if (seq == st.last_seq || t_ns == st.last_t_ns) {
      ++s.duplicates;
      return Verdict::kDuplicate;
    }
    if (t_ns < st.last_t_ns) {
      ++s.out_of_order;
      return Verdict::kOutOfOrder;
    }
    // Differences of arbitrary stamps and counters overflow int64 (found by fuzz/harnesses:
    // lcm_log): saturate instead.
    int64_t seq_step = 0, step = 0;
    if (__builtin_sub_overflow(seq, st.last_seq, &seq_step)) seq_step = seq > st.last_seq ? INT64_MAX : INT64_MIN;
    if (__builtin_sub_overflow(t_ns, st.last_t_ns, &step)) step = INT64_MAX;  // t_ns > last_t_ns here
    if (seq_step > 1 && __builtin_add_overflow(s.lost, seq_step - 1, &s.lost)) s.lost = INT64_MAX;
    if (st.usual_period_ns == 0) {
      st.periods.push_back(step);
      if (st.periods.size() == 50) {
        std::nth_element(st.periods.begin(), st.periods.begin() + 25, st.periods.end());
        st.usual_period_ns = st.periods[25];
        st.periods.clear();
      }
    } else if ((step - 1) / 5 >= st.usual_period_ns) {  // step > 5 usual periods, without overflow
      ++s.gaps;
      s.largest_gap_s = std::max(s.largest_gap_s, step * 1e-9);
    }
  } else {
    s.first_t_ns = t_ns;
  }
  st.any = true;
  st.last_t_ns = t_ns;
  st.last_seq = seq;
  s.last_t_ns = t_ns;
  ++s.accepted;
  return Verdict::kAccept;
}

std::vector<std::string> ChannelMonitor::Problems() const {
  std::vector<std::string> out;
  for (const auto& [name, s] : stats_) {
    if (s.dropped() == 0 && s.lost == 0 && s.gaps == 0) continue;
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "channel '%s': %ld of %ld messages dropped (%ld larger than %zu bytes, %ld malformed, %ld duplicates, "
                  "%ld out of order); %ld lost in transport (sequence gaps); %ld time gaps (largest %.3f s)",
                  name.c_str(), s.dropped(), s.received, s.oversized, max_bytes_, s.malformed, s.duplicates,
                  s.out_of_order, s.lost, s.gaps, s.largest_gap_s);
    out.push_back(buf);
  }
  return out;
}

}  // namespace vical

#pragma once
// What arrives on each channel, and whether to trust it. The same rules apply live (vical ingest)
// and when a recorded log is loaded (lcm-log), so the live view counts what the calibration will
// drop. Per channel, a message is
//   oversized     larger than the bound (never decoded),
//   malformed     not decodable as the channel's type,
//   duplicate     the same sequence number or timestamp as the previous message,
//   out of order  timestamped before the previous accepted message,
// and dropped in each case; otherwise accepted. Sequence numbers that skip values count lost
// messages; a time step far above the channel's usual period counts as a gap.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/data/dataset.h"

namespace vical {

class ChannelMonitor {
 public:
  enum class Verdict { kAccept, kOversized, kMalformed, kDuplicate, kOutOfOrder };

  explicit ChannelMonitor(size_t max_message_bytes = 16u << 20) : max_bytes_(max_message_bytes) {}
  size_t max_message_bytes() const { return max_bytes_; }

  // Size check before decoding.
  Verdict CheckSize(const std::string& channel, size_t bytes);
  // A message that did not decode.
  void Malformed(const std::string& channel);
  // A decoded message with its timestamp and sequence number.
  Verdict Check(const std::string& channel, int64_t t_ns, int64_t seq);

  const std::map<std::string, ChannelStats>& stats() const { return stats_; }
  // One line per channel with anything dropped, lost or gapped (for warnings).
  std::vector<std::string> Problems() const;

 private:
  struct State {
    bool any = false;
    int64_t last_t_ns = 0, last_seq = 0;
    std::vector<int64_t> periods;  // the first 50 steps, until the usual period is known
    int64_t usual_period_ns = 0;   // their median (0: not yet)
  };
  ChannelStats& Stats(const std::string& channel);
  size_t max_bytes_;
  std::map<std::string, ChannelStats> stats_;
  std::map<std::string, State> state_;
};

}  // namespace vical

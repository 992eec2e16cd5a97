#pragma once
// Recordings whose clock stepped back. Where a recorder's clock is reset mid-recording (a host
// clock set by NTP, a sensor restarting), the stamps after the step overlap those before it in
// time: sorting them would interleave two stretches of motion, and joining them end to end would
// join two motions that are not continuous. Neither is used: the streams are split into runs of
// increasing stamps in file (arrival) order, and one run per stream is kept, the same stretch of
// time for the IMU and every camera (ChooseClockRuns); what is left out is named in a note.
#include <cstdint>
#include <string>
#include <vector>

namespace vical {

// A clock that jumped steps back once or twice; a stream whose stamps step back more often is not
// in time order at all, and the sources refuse it.
constexpr size_t kMaxClockRuns = 3;

// A run of increasing stamps: elements [begin, end) of a stream in file order.
struct ClockRun {
  size_t begin = 0, end = 0;
  int64_t first_ns = 0, last_ns = 0;
  int first_line = 0;  // the file line of its first element (0: not from a text file)
  double duration_s() const;
};

// Splits stamps in file order where they step back: below the latest stamp of the current run by
// more than `tolerance_ns` (0: any step back splits). A positive tolerance is for message streams
// (bags, LCM logs), whose messages may arrive slightly out of stamp order: a run then holds such
// small reorderings, for the caller to sort or drop; a run's first_ns and last_ns are its earliest
// and latest. With `confirm` > 0, a step back splits only if the `confirm` stamps after it (as many
// as there are) stay below that latest stamp too: a clock that jumped goes on from where it
// jumped to, while a single late or mis-stamped message is followed by stamps of the old clock and
// stays in the run. `lines`: the file line of each stamp, or empty. Equal consecutive stamps are
// the caller's to refuse.
std::vector<ClockRun> SplitAtBackwardSteps(const std::vector<int64_t>& t_ns, const std::vector<int>& lines = {},
                                           int64_t tolerance_ns = 0, int confirm = 0);

// Message streams (ROS bags, LCM logs), stamps in arrival order: a step back of more than 0.5 s
// confirmed by the next 5 stamps is a clock that jumped (drivers and transports reorder by
// milliseconds, not by half a second); more than kMaxClockRuns - 1 jumps is refused as a stream
// not in time order, naming `where` (file and topic or channel) and the first message.
constexpr int64_t kMessageClockJumpNs = 500'000'000;
constexpr int kMessageClockJumpConfirm = 5;
std::vector<ClockRun> SplitMessageStream(const std::vector<int64_t>& t_ns, const std::string& where);

struct ClockRunChoice {
  size_t imu = 0;              // the IMU run kept
  std::vector<size_t> cameras; // per camera, its run kept
  std::vector<std::string> notes;  // one per stream that had more than one run
};

// Chooses the IMU run whose time range the cameras' runs overlap most (the camera stamps shifted
// by `camera_shift_ns`, the camchain's timeshift_cam_imu where it gives one), and per camera its
// run that overlaps that IMU run most. `imu_where` / `camera_where`: the files, for the notes.
ClockRunChoice ChooseClockRuns(const std::vector<ClockRun>& imu, const std::string& imu_where,
                               const std::vector<std::vector<ClockRun>>& cameras,
                               const std::vector<std::string>& camera_where,
                               const std::vector<int64_t>& camera_shift_ns);

}  // namespace vical

// Stopping a run from another thread, as the workbench's Stop button and Ctrl-C do: the command
// returns with vical::Stopped within a second of the request and its output folder holds no
// results. EuRoC's calibration and discovery (skipped without ../shared/data) and the detection
// pass of a rendered recording.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <thread>

#include "app/commands.h"
#include "core/util/error.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kEuroc = std::string(VICAL_SHARED_DATA) + "/euroc-imu-april";

// Runs `command` on a thread, asks it to stop `after_s` later and returns the seconds from the
// request to the command's return; fails the test if it returned before the request (the stop
// would have tested nothing) or ended otherwise than with vical::Stopped.
double SecondsToStop(const std::function<int()>& command, double after_s) {
  ClearStopRequest();
  std::atomic<bool> returned{false};
  Clock::time_point t_returned;
  std::string outcome = "returned normally";
  std::thread run([&] {
    try {
      command();
    } catch (const Stopped& e) {
      outcome = std::string("stopped: ") + e.what();
    } catch (const std::exception& e) {
      outcome = std::string("failed: ") + e.what();
    }
    t_returned = Clock::now();
    returned = true;
  });
  std::this_thread::sleep_for(std::chrono::duration<double>(after_s));
  const bool early = returned;
  const Clock::time_point t_request = Clock::now();
  RequestStop();
  run.join();
  ClearStopRequest();
  EXPECT_FALSE(early) << "the run ended before the stop request (" << outcome << ")";
  EXPECT_EQ(outcome.rfind("stopped: ", 0), 0u) << outcome;
  std::printf("%s, %.3f s after the request\n", outcome.c_str(), std::chrono::duration<double>(t_returned - t_request).count());
  return std::chrono::duration<double>(t_returned - t_request).count();
}

// No results, no cache: the folder is absent or holds no file at all.
void ExpectNothingWritten(const fs::path& out) {
  if (!fs::exists(out)) return;
  for (const auto& e : fs::recursive_directory_iterator(out))
    EXPECT_FALSE(e.is_regular_file()) << "a stopped run wrote " << e.path();
}

class StopTest : public ::testing::Test {
 protected:
  // GTEST_SKIP only returns from the function it is in: the tests call it themselves.
  static bool HaveEuroc() { return fs::exists(kEuroc + "/mav0/cam0/corners.csv"); }
  testing::TempDir tmp_;
};

TEST_F(StopTest, CalibrationStopsWithinASecondAndWritesNothing) {
  if (!HaveEuroc()) GTEST_SKIP() << "real data not found at " << kEuroc << " (../shared/data next to the source tree); skipping";
  const fs::path out = tmp_.path() / "calibration";
  // 2 s in: optimising (the whole calibration takes about 10 s).
  const double s = SecondsToStop([&] { return RunCommandLine({"calibrate", "--data", kEuroc, "--out", out.string(), "--quiet"}); }, 2.0);
  EXPECT_LT(s, 1.0);
  ExpectNothingWritten(out);
}

TEST_F(StopTest, DiscoveryStopsWithinASecondAndWritesNothing) {
  if (!HaveEuroc()) GTEST_SKIP() << "real data not found at " << kEuroc << " (../shared/data next to the source tree); skipping";
  const fs::path out = tmp_.path() / "discovery";
  // 8 s in: past the starting fit (4-5 s on these machines), in the first steps' score tests,
  // checks and refits (the whole discovery takes 17-22 s); on a slower machine, inside a fit.
  const double s = SecondsToStop([&] { return RunCommandLine({"discover", "--data", kEuroc, "--out", out.string(), "--quiet"}); }, 8.0);
  EXPECT_LT(s, 1.0);
  ExpectNothingWritten(out);
}

TEST_F(StopTest, DetectionPassStopsWithinASecondAndWritesNothing) {
  // A rendered recording: 8 s of 20 Hz images of a checkerboard, with motion blur.
  const fs::path data = tmp_.path() / "rendered";
  ASSERT_EQ(RunCommandLine({"simulate", "--scenario", std::string(VICAL_SOURCE_DIR) + "/profiles/scenarios/checkerboard-blur.yaml",
                         "--out", data.string(), "--duration", "8"}),
            0);
  const fs::path out = tmp_.path() / "detection";
  const double s = SecondsToStop([&] { return RunCommandLine({"detect", "--data", data.string(), "--out", out.string(), "--quiet"}); }, 0.5);
  EXPECT_LT(s, 1.0);
  ExpectNothingWritten(out);
}

}  // namespace
}  // namespace vical

#pragma once
// Live ingest (vical ingest): receive a rig's LCM streams, record every message to an LCM log as
// it arrives, detect the target in a worker, and estimate from the data so far how well each
// calibration parameter is determined, until stopped (Ctrl-C, a duration, or sigma targets met).
// The calibration itself then runs on the recorded log (source lcm-log), so a live session and a
// later replay of its log give the same result.
//
// Threads: the receiver (LCM handle loop: checks, logging, decoding; never blocks on detection),
// detection workers fed through a bounded queue (an image that finds the queue full is still
// logged, only not detected live), and the estimator. Status goes out through a callback; the
// session itself prints nothing.
#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/data/dataset.h"
#include "core/diagnostics/coverage.h"
#include "core/pipeline/profile.h"
#include "core/pipeline/registry.h"

namespace lcm {
class LCM;
}

namespace vical {

// How well the data so far determine the calibration, from a quick fit (the profile's model,
// fewer iterations) on the IMU samples and live detections received until then.
struct LiveEstimate {
  bool ok = false;
  std::string message;  // why not, when !ok
  double data_s = 0;    // seconds of IMU data used
  int frames = 0;       // frames with the target used
  Eigen::Vector3d sigma_translation_m = Eigen::Vector3d::Constant(NAN);
  Eigen::Vector3d sigma_rotation_rad = Eigen::Vector3d::Constant(NAN);
  double sigma_timeshift_s = NAN;
  double wall_s = 0;    // time the estimate took
  bool targets_met = false;
  std::vector<std::string> hints;  // what motion would determine the worst parameter better
};

struct IngestStatus {
  double elapsed_s = 0;
  std::vector<ChannelStats> channels;
  long logged_messages = 0;
  double logged_mib = 0;
  long images_detected = 0, frames_with_target = 0;
  long images_not_detected_live = 0;  // the detection queue was full (they are in the log)
  long images_unusable = 0;           // undecodable, wrongly sized or unsupported encoding
  std::string last_image_problem;     // what was wrong with the latest of those
  std::optional<LiveEstimate> estimate;
  // Per camera (the camchain's order): where the corners of the frames detected so far fell, the
  // same count as `vical detect`'s coverage.json heat map.
  std::vector<CornerHeatMap> coverage;
};

struct IngestResult {
  std::string log_path;
  std::string stop_reason;  // "interrupted", "duration", "sigma targets met"
  IngestStatus status;
  std::vector<LiveEstimate> estimates;  // in the order they were made
};

class IngestSession {
 public:
  // The rig's YAML files come from the profile's data.camchain / data.imu / data.target; they are
  // copied beside the log (`out_dir`), which then holds everything a later run needs.
  IngestSession(const Profile& profile, const PluginRegistry& registry, const std::string& out_dir);
  ~IngestSession();

  // Receives on `lcm` until *stop is set, the profile's duration has passed, or every sigma is
  // below its target. `on_status` is called about once a second from the calling thread.
  IngestResult Run(lcm::LCM* lcm, const std::atomic<bool>* stop, const std::function<void(const IngestStatus&)>& on_status);

  // A live estimate on everything received so far (what the estimator thread does periodically).
  LiveEstimate EstimateNow();
  IngestStatus Status() const;
  // True while Run is subscribed: a message published before that is not received (memq:// drops
  // it; a publisher in the same process waits for this).
  bool Listening() const;
  const std::string& log_path() const;

  struct State;  // defined in ingest.cc (threads' shared state)

 private:
  std::unique_ptr<State> s_;
};

// Hints for the least determined parameters of an estimate (also used by the terminal view).
std::vector<std::string> MotionHints(const LiveEstimate& e, const IngestSection& targets);

}  // namespace vical

// The LCM plugin's commands: ingest, publish, log-info.
#include "plugins/lcm/lcm_commands.h"
#include "plugins/lcm/log_reader.h"

#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/cli/command_line.h"
#include "core/io/json_writer.h"
#include "core/pipeline/controller.h"
#include "core/util/error.h"
#include "plugins/lcm/ingest.h"
#include "plugins/lcm/publish.h"

namespace vical {
namespace {

std::atomic<bool> g_interrupted{false};
void OnSigint(int) { g_interrupted = true; }

std::string SigmaText(const LiveEstimate& e) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "t [mm] %.3f %.3f %.3f  rot [deg] %.4f %.4f %.4f  dt [ms] %.4f",
                e.sigma_translation_m.x() * 1e3, e.sigma_translation_m.y() * 1e3, e.sigma_translation_m.z() * 1e3,
                e.sigma_rotation_rad.x() * 180 / M_PI, e.sigma_rotation_rad.y() * 180 / M_PI,
                e.sigma_rotation_rad.z() * 180 / M_PI, e.sigma_timeshift_s * 1e3);
  return buf;
}

// The live view: one block, redrawn in place on a terminal, appended every 5 s otherwise.
class LiveView {
 public:
  explicit LiveView(bool quiet) : tty_(isatty(fileno(stdout)) != 0), quiet_(quiet) {}
  void operator()(const IngestStatus& s) {
    if (quiet_ || (!tty_ && s.elapsed_s - last_print_ < 5)) return;
    last_print_ = s.elapsed_s;
    std::string text;
    char buf[512];
    std::snprintf(buf, sizeof buf, "ingest %.0f s: %ld messages logged (%.1f MiB); %ld images detected, %ld with the target%s\n",
                  s.elapsed_s, s.logged_messages, s.logged_mib, s.images_detected, s.frames_with_target,
                  s.images_not_detected_live ? (", " + std::to_string(s.images_not_detected_live) + " not detected live").c_str() : "");
    text += buf;
    if (s.images_unusable > 0)
      text += "  " + std::to_string(s.images_unusable) + " images unusable, latest " + s.last_image_problem + "\n";
    for (const ChannelStats& c : s.channels) {
      std::snprintf(buf, sizeof buf, "  %-16s %7.1f Hz  %7ld ok  dropped %ld (%ld malformed, %ld oversized, %ld dup, %ld out of order)  lost %ld  gaps %ld\n",
                    c.channel.c_str(), c.rate_hz(), c.accepted, c.dropped(), c.malformed, c.oversized, c.duplicates,
                    c.out_of_order, c.lost, c.gaps);
      text += buf;
    }
    if (s.estimate) {
      const LiveEstimate& e = *s.estimate;
      if (e.ok) {
        text += "  sigmas (" + std::to_string(static_cast<int>(e.data_s)) + " s of data): " + SigmaText(e) +
                (e.targets_met ? "  [targets met]" : "") + "\n";
        for (const auto& h : e.hints) text += "  hint: " + h + "\n";
      } else {
        text += "  sigmas: " + e.message + "\n";
      }
    }
    if (tty_ && lines_ > 0) std::printf("\033[%dA\033[J", lines_);
    std::fputs(text.c_str(), stdout);
    std::fflush(stdout);
    lines_ = static_cast<int>(std::count(text.begin(), text.end(), '\n'));
  }

 private:
  bool tty_, quiet_;
  double last_print_ = -1e9;
  int lines_ = 0;
};

void WriteIngestJson(const IngestResult& r, const std::string& path) {
  JsonWriter w;
  w.BeginObject();
  w.Key("log").Value(r.log_path);
  w.Key("stop_reason").Value(r.stop_reason);
  w.Key("elapsed_s").Value(r.status.elapsed_s);
  w.Key("logged_messages").Value(static_cast<long long>(r.status.logged_messages));
  w.Key("images_detected_live").Value(static_cast<long long>(r.status.images_detected));
  w.Key("images_not_detected_live").Value(static_cast<long long>(r.status.images_not_detected_live));
  w.Key("images_unusable").Value(static_cast<long long>(r.status.images_unusable));
  w.Key("live_estimates").BeginArray();
  for (const LiveEstimate& e : r.estimates) {
    w.BeginObject();
    w.Key("ok").Value(e.ok);
    w.Key("data_s").Value(e.data_s);
    w.Key("frames").Value(e.frames);
    w.Key("sigma_translation_m").Value(Eigen::VectorXd(e.sigma_translation_m));
    w.Key("sigma_rotation_rad").Value(Eigen::VectorXd(e.sigma_rotation_rad));
    w.Key("sigma_timeshift_s").Value(e.sigma_timeshift_s);
    w.Key("wall_s").Value(e.wall_s);
    w.EndObject();
  }
  w.EndArray();
  w.EndObject();
  w.WriteFile(path);
}

int IngestCommand(const Args& a, PluginRegistry& registry) {
  Profile profile = ProfileForRun(a, &registry);
  if (a.Has("--url")) profile.ingest.url = a.Get("--url");
  profile.ingest.duration_s = a.GetDouble("--duration", profile.ingest.duration_s);
  profile.ingest.Check();
  lcm::LCM lcm(profile.ingest.url);
  if (!lcm.good()) VICAL_THROW("ingest: cannot open LCM at '" << profile.ingest.url << "'");
  IngestSession session(profile, registry, a.Get("--out"));
  // Ctrl-C ends the recording (not the command): the calibration of what was recorded follows,
  // under the handlers the command started with.
  g_interrupted = false;
  const auto previous_int = std::signal(SIGINT, OnSigint);
  const auto previous_term = std::signal(SIGTERM, OnSigint);
  std::printf("ingest: listening on %s, recording to %s (Ctrl-C to stop)\n", profile.ingest.url.c_str(),
              session.log_path().c_str());
  std::fflush(stdout);
  LiveView view(a.Has("--quiet"));
  const IngestResult r = session.Run(&lcm, &g_interrupted, [&](const IngestStatus& s) { view(s); });
  std::signal(SIGINT, previous_int);
  std::signal(SIGTERM, previous_term);
  WriteIngestJson(r, (std::filesystem::path(a.Get("--out")) / "ingest.json").string());
  std::printf("ingest stopped (%s) after %.1f s; %ld messages in %s\n", r.stop_reason.c_str(), r.status.elapsed_s,
              r.status.logged_messages, r.log_path.c_str());

  // The calibration runs on the recording, exactly as a later `vical calibrate` of the log would.
  Profile from_log = profile;
  from_log.data.source = "lcm-log";
  from_log.data.path = r.log_path;
  ProgressPrinter printer(a.Has("--quiet"));
  const RunCallbacks cb = PrinterCallbacks(&printer);
  LoadOptions load;
  load.output_dir = a.Get("--out");
  const Dataset dataset = LoadDataset(from_log, registry, cb, load);
  const CalibrationReport report = CalibrateDataset(dataset, from_log, registry, cb, /*with_plots=*/true);
  WriteCalibrationOutputs(report, a.Get("--out"));
  std::printf("%s", FormatSummary(report).c_str());
  if (!r.estimates.empty() && r.estimates.back().ok && report.covariance_ok) {
    LiveEstimate final_sigmas;
    final_sigmas.sigma_translation_m = report.sigma_translation_m;
    final_sigmas.sigma_rotation_rad = report.sigma_rotation_rad;
    final_sigmas.sigma_timeshift_s = report.sigma_timeshift_s;
    std::printf("\nlast live sigmas (%.0f s of data): %s\nfinal sigmas:                    %s\n", r.estimates.back().data_s,
                SigmaText(r.estimates.back()).c_str(), SigmaText(final_sigmas).c_str());
  }
  std::printf("\nresults written to %s (recording.lcmlog with the rig's YAML files, ingest.json, results.json, ...)\n",
              a.Get("--out").c_str());
  return 0;
}

int PublishCommand(const Args& a, PluginRegistry& registry) {
  if (a.Has("--url") == a.Has("--to-log"))
    VICAL_THROW("publish needs --data ASL_FOLDER and one of --url URL or --to-log FILE");
  const Profile profile = ProfileForRun(a, &registry);
  PublishOptions o;
  o.topics = profile.data.topics;
  o.speed = a.GetDouble("--speed", a.Has("--to-log") ? 0.0 : 1.0);
  o.image_encoding = a.Get("--encoding", o.image_encoding);
  ProgressPrinter printer(a.Has("--quiet"));
  PublishStats stats;
  if (a.Has("--to-log")) {
    lcm::LogFile log(a.Get("--to-log"), "w");
    if (!log.good()) VICAL_THROW(a.Get("--to-log") << ": cannot be written");
    int64_t n = 0;
    stats = PublishAslFolder(a.Get("--data"), registry, o, [&](const std::string& ch, int64_t t_ns, const void* data, int size) {
      lcm::LogEvent ev;
      ev.eventnum = n++;
      ev.timestamp = t_ns / 1000;  // receive time: the measurement time, in microseconds
      ev.channel = ch;
      ev.datalen = size;
      ev.data = const_cast<void*>(data);
      log.writeEvent(&ev);
    }, nullptr, [&](const ProgressEvent& e) { printer(e); });
  } else {
    lcm::LCM lcm(a.Get("--url"));
    if (!lcm.good()) VICAL_THROW("publish: cannot open LCM at '" << a.Get("--url") << "'");
    g_interrupted = false;
    const auto previous_int = std::signal(SIGINT, OnSigint);
    stats = PublishAslFolder(a.Get("--data"), registry, o, [&](const std::string& ch, int64_t, const void* data, int size) {
      lcm.publish(ch, data, static_cast<unsigned>(size));
    }, &g_interrupted, [&](const ProgressEvent& e) { printer(e); });
    std::signal(SIGINT, previous_int);
  }
  std::printf("published %ld IMU samples, %ld images, %ld corner sets, %ld sensor samples (%.1f s of data)\n", stats.imu,
              stats.images, stats.corners, stats.sensor_samples, stats.duration_s);
  if (stats.sensor_samples > 0)
    std::printf("sensor streams are read from a log with their configuration beside it: mav0/<name>/sensor.yaml as "
                "<name>.yaml next to imu.yaml\n");
  return 0;
}

int LogInfoCommand(const Args& a, PluginRegistry&) {
  LcmLogReader log(a.positional[0], 0);  // sizes only
  struct Count {
    long events = 0;
    double bytes = 0;
  };
  std::map<std::string, Count> channels;
  long events = 0;
  int64_t first = 0, last = 0;
  while (const LcmLogEvent* ev = log.Next()) {
    if (events++ == 0) first = ev->timestamp_us;
    last = ev->timestamp_us;
    ++channels[ev->channel].events;
    channels[ev->channel].bytes += static_cast<double>(ev->size);
  }
  if (log.skipped_bytes() > 0)
    std::printf("%s: %llu bytes that are not events were skipped (a damaged log)\n", a.positional[0].c_str(),
                static_cast<unsigned long long>(log.skipped_bytes()));
  std::printf("%s: %ld events, receive times %lld .. %lld us (%.3f s)\n", a.positional[0].c_str(), events,
              static_cast<long long>(first), static_cast<long long>(last), (last - first) * 1e-6);
  for (const auto& [ch, c] : channels)
    std::printf("  %-20s %8ld events %10.1f KiB\n", ch.c_str(), c.events, c.bytes / 1024);
  return 0;
}

}  // namespace

void RegisterLcmCommands(PluginRegistry* r) {
  r->AddCommand({"ingest",
                 "live LCM ingest: records the rig's messages with live detection and sigmas, then calibrates",
                 {{"--profile", "FILE", "profile with the rig's YAML files (data.camchain, data.imu, data.target) and "
                                        "its ingest section",
                   true},
                  {"--out", "DIR", "output folder: recording.lcmlog, the YAML files, ingest.json and the calibration",
                   true},
                  {"--url", "URL", "LCM URL to listen on (default: the profile's ingest.url)"},
                  {"--duration", "S", "stop recording after S seconds (default: on Ctrl-C or the sigma targets)"},
                  {"--quiet", "", "no live view or progress bars"}},
                 "vical ingest --profile rig.yaml --out out/live --duration 60",
                 false,
                 IngestCommand});
  r->AddCommand({"publish", "publishes an ASL folder as vical_lcm messages, live or into an LCM log",
                 {{"--data", "ASL_DIR", "the ASL folder to publish", true},
                  {"--url", "URL", "publish live on this LCM URL (one of --url, --to-log)"},
                  {"--to-log", "FILE", "write an LCM log instead (one of --url, --to-log)"},
                  {"--speed", "X", "playback speed for --url (1: real time, 0: as fast as possible)"},
                  {"--encoding", "mono8|png", "image encoding of the image_t messages"},
                  {"--profile", "FILE", "profile whose data.topics name the channels"},
                  {"--quiet", "", "no progress bar"}},
                 "vical publish --data ../shared/data/euroc-imu-april --to-log out/euroc.lcmlog",
                 false,
                 PublishCommand});
  r->AddCommand({"log-info", "the channels of an LCM log with their events and sizes",
                 {{"FILE", "", "the LCM log (.lcmlog)", true}},
                 "vical log-info out/euroc.lcmlog",
                 false,
                 LogInfoCommand});
}

}  // namespace vical

// Live ingest over LCM, in one process (memq://): a simulated recording published as vical_lcm
// messages is recorded completely and calibrates like the folder it came from; malformed,
// oversized, duplicated and out-of-order messages are counted and change nothing; the live sigmas
// agree with the final ones. (tests/lcm/*.sh run the separate-process cases: a killed ingest, and
// real UDP multicast in a private network namespace.)
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "core/pipeline/controller.h"
#include "core/simulation/simulator.h"
#include "core/util/error.h"
#include "plugins/lcm/ingest.h"
#include "plugins/lcm/log_reader.h"
#include "plugins/lcm/publish.h"
#include "plugins/lcm/register_lcm.h"
#include "plugins/register_builtins.h"
#include "tests/support/temp_dir.h"
#include "tests/support/thermometer_sensor.h"
#include "vical_lcm/corners_t.hpp"
#include "vical_lcm/imu_t.hpp"
#include "vical_lcm/sensor_t.hpp"

namespace vical {
namespace {

namespace fs = std::filesystem;

// vical's LCM log reader against liblcm's, on logs liblcm wrote. Cut short (a killed writer) both
// give the same events. With bytes that are not an event between two events, beginning with a
// sync word (a damaged log), liblcm takes them for an event and loses the ones after it; vical's
// reader skips them and gives every event written before the cut.
TEST(LcmLogReader, ReadsWhatLiblcmReadsAndRecoversWhatItLoses) {
  testing::TempDir dir;
  const std::string path = (dir.path() / "log.lcmlog").string();
  std::vector<std::pair<std::string, std::string>> written;
  auto write = [&](const std::string& mode, int first, int n) {
    lcm::LogFile log(path, mode);
    ASSERT_TRUE(log.good());
    for (int k = first; k < first + n; ++k) {
      std::string payload(static_cast<size_t>(10 + 7 * k), static_cast<char>('a' + k));
      lcm::LogEvent ev;
      ev.eventnum = k;
      ev.timestamp = 1000 * k;
      ev.channel = k % 2 ? "cam0" : "imu0";
      ev.datalen = static_cast<int32_t>(payload.size());
      ev.data = payload.data();
      log.writeEvent(&ev);
      written.emplace_back(ev.channel, payload);
    }
  };
  using Events = std::vector<std::pair<std::string, std::string>>;
  auto read_liblcm = [&] {
    Events out;
    lcm::LogFile log(path, "r");
    while (const lcm::LogEvent* ev = log.readNextEvent())
      out.emplace_back(ev->channel, std::string(static_cast<const char*>(ev->data), ev->datalen));
    return out;
  };
  auto read_vical = [&](uint64_t* skipped) {
    Events out;
    LcmLogReader reader(path, 1u << 20);
    while (const LcmLogEvent* ev = reader.Next()) out.emplace_back(ev->channel, std::string(ev->data.begin(), ev->data.end()));
    *skipped = reader.skipped_bytes();
    return out;
  };
  uint64_t skipped = 0;

  write("w", 0, 4);
  fs::resize_file(path, fs::file_size(path) - 5);  // the last event cut short
  const Events cut = read_vical(&skipped);
  EXPECT_EQ(cut, Events(written.begin(), written.begin() + 3));
  EXPECT_EQ(cut, read_liblcm());
  EXPECT_EQ(skipped, 0u);

  written.clear();
  write("w", 0, 3);
  { std::ofstream(path, std::ios::app | std::ios::binary) << std::string("\xed\xa1\xda\x01 not an event", 17); }
  write("a", 3, 3);
  fs::resize_file(path, fs::file_size(path) - 5);
  const Events damaged = read_vical(&skipped);
  EXPECT_EQ(damaged, Events(written.begin(), written.begin() + 5));
  EXPECT_EQ(skipped, 17u);
  const Events theirs = read_liblcm();
  ASSERT_LE(theirs.size(), damaged.size());
  EXPECT_EQ(theirs, Events(damaged.begin(), damaged.begin() + theirs.size()));
  std::printf("damaged log: liblcm read %zu of the 5 events before the cut, vical's reader 5\n", theirs.size());
}
using ::testing::HasSubstr;

const std::string kProfiles = std::string(VICAL_SOURCE_DIR) + "/profiles/";

class LcmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    RegisterBuiltinPlugins(&registry_);
    RegisterLcmPlugins(&registry_);
  }
  // A simulated recording of the 2013 paper's scenario: `seconds` long, rendered or with corners.
  fs::path Simulated(double seconds, bool images) {
    Scenario sc = LoadScenario(kProfiles + "scenarios/paper-2013.yaml");
    sc.duration_s = seconds;
    sc.render_images = images;
    SimulationTruth truth;
    const Dataset d = Simulate(sc, registry_, 0, &truth);
    const fs::path dir = dir_.path() / (images ? "sim-images" : "sim-corners");
    WriteSimulation(sc, d, truth, dir.string());
    return dir;
  }
  // The profile for ingesting that recording (its YAML files, the simulation's pixel noise).
  Profile IngestProfile(const fs::path& sim) {
    Profile p = LoadProfile(kProfiles + "sim-paper-2013.yaml");
    p.data.camchain = (sim / "camchain.yaml").string();
    p.data.imu = (sim / "imu.yaml").string();
    p.data.target = (sim / "target.yaml").string();
    p.ingest.url = "memq://";
    p.ingest.estimate_every_s = 1000;  // the tests ask for estimates themselves
    p.ingest.min_data_s = 1;
    return p;
  }
  Dataset Load(Profile p, const std::string& source, const std::string& path, std::vector<std::string>* warnings = nullptr) {
    p.data.source = source;
    p.data.path = path;
    return LoadDataset(p, registry_, {nullptr, [&](const std::string& w) { if (warnings) warnings->push_back(w); }});
  }
  // Runs an ingest session on `lcm` while `publish` sends; stops once the number of messages
  // `publish` returns has been logged.
  IngestResult Ingest(IngestSession* session, lcm::LCM* lcm, const std::function<long()>& publish) {
    std::atomic<bool> stop{false};
    std::thread publisher([&] {
      // Not before the session subscribed: memq:// drops what nobody listens to (under load the
      // first IMU sample was once lost here).
      const auto subscribed_by = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (!session->Listening() && std::chrono::steady_clock::now() < subscribed_by)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      const long expected = publish();
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
      while (session->Status().logged_messages < expected && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      stop = true;
    });
    IngestResult r = session->Run(lcm, &stop, {});
    publisher.join();
    return r;
  }
  static long CountEvents(const std::string& log_path) {
    lcm::LogFile log(log_path, "r");
    long n = 0;
    while (log.readNextEvent()) ++n;
    return n;
  }
  PluginRegistry registry_;
  testing::TempDir dir_;
};

// Every message of the stream is in the log, and calibrating from the log gives the result of
// calibrating from the folder (the same measurements, so the same numbers).
TEST_F(LcmTest, StreamIsRecordedCompletelyAndCalibratesLikeTheFolder) {
  const fs::path sim = Simulated(8, /*images=*/true);
  const Profile profile = IngestProfile(sim);
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  IngestSession session(profile, registry_, (dir_.path() / "ingest").string());
  PublishStats sent;
  const IngestResult r = Ingest(&session, &lcm, [&] {
    PublishOptions o;
    o.speed = 4;  // faster than real time
    sent = PublishAslFolder(sim.string(), registry_, o, [&](const std::string& ch, int64_t, const void* data, int size) {
      lcm.publish(ch, data, static_cast<unsigned>(size));
    });
    return sent.imu + sent.images;
  });
  EXPECT_EQ(r.status.logged_messages, sent.imu + sent.images);
  EXPECT_EQ(r.status.images_unusable, 0) << r.status.last_image_problem;
  EXPECT_GT(r.status.images_detected, 0);
  const long published = sent.imu + sent.images;
  EXPECT_EQ(CountEvents(session.log_path()), published);
  const Dataset folder = Load(profile, "asl", sim.string());
  const Dataset log = Load(profile, "lcm-log", session.log_path());
  ASSERT_EQ(folder.imu.samples.size(), log.imu.samples.size());
  for (size_t i = 0; i < folder.imu.samples.size(); ++i) {
    ASSERT_EQ(folder.imu.samples[i].t_ns, log.imu.samples[i].t_ns);
    ASSERT_EQ(folder.imu.samples[i].accel, log.imu.samples[i].accel);
  }
  const auto& fa = folder.cameras.at(0).frames;
  const auto& fb = log.cameras.at(0).frames;
  ASSERT_EQ(fa.size(), fb.size());
  for (size_t i = 0; i < fa.size(); ++i) {
    ASSERT_EQ(fa[i].corners.size(), fb[i].corners.size()) << i;
    for (size_t k = 0; k < fa[i].corners.size(); ++k) ASSERT_EQ(fa[i].corners[k].uv, fb[i].corners[k].uv);
  }
  const CalibrationReport a = CalibrateDataset(folder, profile, registry_, {});
  const CalibrationReport b = CalibrateDataset(log, profile, registry_, {});
  EXPECT_TRUE(a.T_cam_imu.Matrix() == b.T_cam_imu.Matrix());
  EXPECT_EQ(a.timeshift_cam_imu_s, b.timeshift_cam_imu_s);
  EXPECT_EQ(a.sigma_translation_m, b.sigma_translation_m);
}

// Malformed, oversized, duplicated and out-of-order messages injected into the stream are counted
// live and when the log is loaded, and leave the calibration of the valid messages unchanged.
TEST_F(LcmTest, BadMessagesAreCountedAndChangeNothing) {
  const fs::path sim = Simulated(15, /*images=*/false);
  Profile profile = IngestProfile(sim);
  profile.ingest.max_message_mib = 1;
  lcm::LCM lcm("memq://");
  IngestSession session(profile, registry_, (dir_.path() / "ingest-bad").string());
  long imu_seen = 0, cam_seen = 0;
  const IngestResult r = Ingest(&session, &lcm, [&] {
    long sent = 0;
    auto publish = [&](const std::string& ch, const void* data, int size) {
      lcm.publish(ch, data, static_cast<unsigned>(size));
      ++sent;
    };
    PublishOptions o;
    o.speed = 0;
    PublishAslFolder(sim.string(), registry_, o, [&](const std::string& ch, int64_t t_ns, const void* data, int size) {
      publish(ch, data, size);
      if (ch == "imu0") {
        ++imu_seen;
        if (imu_seen == 100) {
          const std::vector<uint8_t> junk(50, 0xA5);
          publish(ch, junk.data(), static_cast<int>(junk.size()));  // malformed
        } else if (imu_seen == 200) {
          publish(ch, data, size);  // duplicate
        } else if (imu_seen == 300) {
          vical_lcm::imu_t m{};  // an old timestamp with absurd values: out of order
          m.t_ns = t_ns - 1'000'000'000;
          m.seq = 1'000'000;
          for (int i = 0; i < 3; ++i) m.angular_velocity[i] = 100, m.specific_force[i] = 1000;
          std::vector<uint8_t> buf(static_cast<size_t>(m.getEncodedSize()));
          m.encode(buf.data(), 0, static_cast<int>(buf.size()));
          publish(ch, buf.data(), static_cast<int>(buf.size()));
        }
      } else if (++cam_seen == 10) {
        const std::vector<uint8_t> huge(3u << 19, 0);  // 1.5 MiB, above the 1 MiB bound
        publish(ch, huge.data(), static_cast<int>(huge.size()));
        const std::vector<uint8_t> junk(80, 0x5A);
        publish(ch, junk.data(), static_cast<int>(junk.size()));
      }
    });
    return sent - 1;  // the oversized message is not logged
  });
  std::map<std::string, ChannelStats> live;
  for (const auto& c : r.status.channels) live[c.channel] = c;
  EXPECT_EQ(live["imu0"].malformed, 1);
  EXPECT_EQ(live["imu0"].duplicates, 1);
  EXPECT_EQ(live["imu0"].out_of_order, 1);
  EXPECT_EQ(live["cam0"].oversized, 1);
  EXPECT_EQ(live["cam0"].malformed, 1);
  EXPECT_EQ(live["imu0"].lost, 0);

  std::vector<std::string> warnings;
  const Dataset log = Load(profile, "lcm-log", session.log_path(), &warnings);
  std::map<std::string, ChannelStats> loaded;
  for (const auto& c : log.channels) loaded[c.channel] = c;
  EXPECT_EQ(loaded["imu0"].malformed, 1);
  EXPECT_EQ(loaded["imu0"].duplicates, 1);
  EXPECT_EQ(loaded["imu0"].out_of_order, 1);
  EXPECT_EQ(loaded["cam0"].malformed, 1);
  std::string all;
  for (const auto& w : warnings) all += w + "\n";
  EXPECT_THAT(all, HasSubstr("channel 'imu0': 3 of"));

  const Dataset folder = Load(profile, "asl", sim.string());
  const CalibrationReport a = CalibrateDataset(folder, profile, registry_, {});
  const CalibrationReport b = CalibrateDataset(log, profile, registry_, {});
  EXPECT_TRUE(a.T_cam_imu.Matrix() == b.T_cam_imu.Matrix());
  EXPECT_EQ(a.timeshift_cam_imu_s, b.timeshift_cam_imu_s);
  EXPECT_FALSE(b.channels.empty()) << "the report carries the channel accounting";
}

// A sensor plugin's stream (mav0/temp0) published from the folder as sensor_t on its channel is read
// back from the log to the folder's samples exactly, configured by temp0.yaml beside imu.yaml; a
// sensor_t with the wrong number of values is counted malformed on the channel; a log without the
// stream's messages is refused naming the channel.
TEST_F(LcmTest, ASensorStreamTravelsThroughTheLogAsSensorMessages) {
  testing::AddThermometer(&registry_);
  const fs::path sim = Simulated(6, /*images=*/false);
  fs::create_directories(sim / "mav0/temp0");
  std::ofstream(sim / "mav0/temp0/sensor.yaml") << "sensor_type: thermometer\nnoise_density: 0.1\n";
  {
    std::ofstream csv(sim / "mav0/temp0/data.csv");
    csv << "#timestamp [ns],T [degC]\n";
    for (int k = 0; k < 50; ++k) csv << 1000000000000LL + k * 100000000LL << "," << 20 + 0.01 * k << "\n";
  }
  fs::copy_file(sim / "mav0/temp0/sensor.yaml", sim / "temp0.yaml");  // beside imu.yaml (the profile's)
  const Profile profile = IngestProfile(sim);
  const std::string path = (dir_.path() / "sensor.lcmlog").string();
  PublishStats sent;
  {
    lcm::LogFile log(path, "w");
    long n = 0;
    PublishOptions o;
    o.speed = 0;
    auto write = [&](const std::string& ch, int64_t t_ns, const void* data, int size) {
      lcm::LogEvent ev{n++, t_ns / 1000, ch, size, const_cast<void*>(data)};
      log.writeEvent(&ev);
    };
    sent = PublishAslFolder(sim.string(), registry_, o, write);
    vical_lcm::sensor_t bad{};
    bad.t_ns = 1000000000000LL + 60 * 100000000LL;
    bad.seq = 50;
    bad.count = 2;
    bad.values = {1, 2};  // the thermometer has one field
    std::vector<uint8_t> buf(static_cast<size_t>(bad.getEncodedSize()));
    bad.encode(buf.data(), 0, static_cast<int>(buf.size()));
    write("temp0", bad.t_ns, buf.data(), static_cast<int>(buf.size()));
  }
  EXPECT_EQ(sent.sensor_samples, 50);
  const Dataset folder = Load(profile, "asl", sim.string());
  const Dataset log = Load(profile, "lcm-log", path);
  ASSERT_EQ(folder.sensors.size(), 1u);
  ASSERT_EQ(log.sensors.size(), 1u);
  EXPECT_EQ(log.sensors[0].name, "temp0");
  EXPECT_EQ(log.sensors[0].type, "thermometer");
  ASSERT_EQ(log.sensors[0].samples.size(), folder.sensors[0].samples.size());
  for (size_t i = 0; i < log.sensors[0].samples.size(); ++i) {
    EXPECT_EQ(log.sensors[0].samples[i].t_ns, folder.sensors[0].samples[i].t_ns);
    EXPECT_EQ(log.sensors[0].samples[i].values, folder.sensors[0].samples[i].values);
  }
  std::map<std::string, ChannelStats> channels;
  for (const auto& c : log.channels) channels[c.channel] = c;
  EXPECT_EQ(channels["temp0"].accepted, 50);
  EXPECT_EQ(channels["temp0"].malformed, 1);

  // A log holding no sensor_t on the stream's channel (published before the stream existed).
  fs::rename(sim / "mav0/temp0", dir_.path() / "temp0-away");
  const std::string bare = (dir_.path() / "bare.lcmlog").string();
  {
    lcm::LogFile out(bare, "w");
    long n = 0;
    PublishOptions o;
    o.speed = 0;
    PublishAslFolder(sim.string(), registry_, o, [&](const std::string& ch, int64_t t_ns, const void* data, int size) {
      lcm::LogEvent ev{n++, t_ns / 1000, ch, size, const_cast<void*>(data)};
      out.writeEvent(&ev);
    });
  }
  try {
    Load(profile, "lcm-log", bare);
    ADD_FAILURE() << "a log without the stream's messages loaded";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr(bare + ": no messages (vical_lcm.sensor_t, 1 value(s) each) on channel 'temp0' of sensor stream 'temp0'"));
  }
}

// The recorder's clock steps back by 3 s at 8 s into a 15-s log, in the IMU's and the corners'
// stamps alike (the log's own event times go on): the lcm-log source keeps the 8 s before the step
// on both channels, with a note each naming it, and exactly the folder's measurements there.
TEST_F(LcmTest, ClockJumpInALogKeepsOnePartOfEveryChannel) {
  const fs::path sim = Simulated(15, /*images=*/false);
  const Profile profile = IngestProfile(sim);
  const Dataset folder = Load(profile, "asl", sim.string());
  const int64_t t0 = folder.imu.samples.front().t_ns, jump_at = t0 + 8'000'000'000, back = 3'000'000'000;
  const std::string path = (dir_.path() / "jumped.lcmlog").string();
  {
    lcm::LogFile log(path, "w");
    ASSERT_TRUE(log.good());
    int64_t n = 0;
    PublishOptions o;
    o.speed = 0;
    PublishAslFolder(sim.string(), registry_, o, [&](const std::string& ch, int64_t t_ns, const void* data, int size) {
      std::vector<uint8_t> buf(static_cast<const uint8_t*>(data), static_cast<const uint8_t*>(data) + size);
      if (t_ns >= jump_at) {
        auto restamp = [&](auto m) {
          ASSERT_EQ(m.decode(buf.data(), 0, size), size);
          m.t_ns -= back;
          buf.resize(static_cast<size_t>(m.getEncodedSize()));
          m.encode(buf.data(), 0, static_cast<int>(buf.size()));
        };
        if (ch == "imu0") restamp(vical_lcm::imu_t{});
        else restamp(vical_lcm::corners_t{});
      }
      lcm::LogEvent ev;
      ev.eventnum = n++;
      ev.timestamp = t_ns / 1000;  // the log's clock did not jump
      ev.channel = ch;
      ev.datalen = static_cast<int32_t>(buf.size());
      ev.data = buf.data();
      log.writeEvent(&ev);
    });
  }
  std::vector<std::string> warnings;
  const Dataset d = Load(profile, "lcm-log", path, &warnings);
  std::string all;
  for (const auto& w : warnings) all += w + "\n";
  ASSERT_EQ(d.notes.size(), 2u) << all;
  EXPECT_THAT(all, HasSubstr("channel imu0: the timestamps step back (by 2.995 s at message 1600)"));
  EXPECT_THAT(all, HasSubstr("channel cam0: the timestamps step back"));
  std::vector<ImuSample> before;
  for (const ImuSample& s : folder.imu.samples)
    if (s.t_ns < jump_at) before.push_back(s);
  ASSERT_EQ(d.imu.samples.size(), before.size());
  for (size_t i = 0; i < before.size(); ++i) {
    ASSERT_EQ(d.imu.samples[i].t_ns, before[i].t_ns);
    ASSERT_EQ(d.imu.samples[i].gyro, before[i].gyro);
  }
  size_t frames = 0;
  for (const CameraFrame& f : folder.cameras.at(0).frames) frames += f.t_ns < jump_at;
  ASSERT_EQ(d.cameras.at(0).frames.size(), frames);
  for (size_t i = 0; i < frames; ++i) {
    ASSERT_EQ(d.cameras[0].frames[i].t_ns, folder.cameras[0].frames[i].t_ns);
    ASSERT_EQ(d.cameras[0].frames[i].corners.size(), folder.cameras[0].frames[i].corners.size());
  }
  // Nothing of the part left out is counted as out of order.
  for (const ChannelStats& c : d.channels) EXPECT_EQ(c.out_of_order, 0) << c.channel;
}

// The live sigmas: at the end of the stream they are the final calibration's (same data, same
// model; the live fit stops after 20 iterations); half way through they are larger by about
// sqrt(2), as sigmas of a stationary motion shrink with the square root of its duration.
TEST_F(LcmTest, LiveSigmasAgreeWithTheFinalCalibration) {
  const fs::path sim = Simulated(30, /*images=*/false);
  const Profile profile = IngestProfile(sim);
  lcm::LCM lcm("memq://");
  IngestSession session(profile, registry_, (dir_.path() / "ingest-live").string());
  LiveEstimate half;
  const IngestResult r = Ingest(&session, &lcm, [&] {
    PublishOptions o;
    o.speed = 0;
    long sent = 0;
    int64_t t_first = -1;
    PublishAslFolder(sim.string(), registry_, o, [&](const std::string& ch, int64_t t_ns, const void* data, int size) {
      if (t_first < 0) t_first = t_ns;
      if (!half.ok && t_ns - t_first > 15'000'000'000) {
        // Let the receiver catch up with what was sent, then estimate as the live view would.
        while (session.Status().logged_messages < sent) std::this_thread::sleep_for(std::chrono::milliseconds(5));
        half = session.EstimateNow();
      }
      lcm.publish(ch, data, static_cast<unsigned>(size));
      ++sent;
    });
    return sent;
  });
  ASSERT_TRUE(half.ok) << half.message;
  const LiveEstimate end = session.EstimateNow();
  ASSERT_TRUE(end.ok) << end.message;
  const Dataset log = Load(profile, "lcm-log", r.log_path);
  const CalibrationReport final_report = CalibrateDataset(log, profile, registry_, {});
  ASSERT_TRUE(final_report.covariance_ok);
  const double scale = std::sqrt(end.data_s / half.data_s);
  for (int i = 0; i < 3; ++i) {
    const double t_end = end.sigma_translation_m[i] / final_report.sigma_translation_m[i];
    const double r_end = end.sigma_rotation_rad[i] / final_report.sigma_rotation_rad[i];
    EXPECT_NEAR(t_end, 1.0, 0.05) << "translation " << i;
    EXPECT_NEAR(r_end, 1.0, 0.05) << "rotation " << i;
    const double t_half = half.sigma_translation_m[i] / final_report.sigma_translation_m[i] / scale;
    const double r_half = half.sigma_rotation_rad[i] / final_report.sigma_rotation_rad[i] / scale;
    EXPECT_GT(t_half, 0.7) << "translation " << i;
    EXPECT_LT(t_half, 1.4) << "translation " << i;
    EXPECT_GT(r_half, 0.7) << "rotation " << i;
    EXPECT_LT(r_half, 1.4) << "rotation " << i;
    std::printf("axis %d: live/final at the end t %.3f r %.3f; half way, over sqrt(duration ratio) t %.3f r %.3f\n", i,
                t_end, r_end, t_half, r_half);
  }
  EXPECT_NEAR(end.sigma_timeshift_s / final_report.sigma_timeshift_s, 1.0, 0.05);
}

// With sigma targets in the profile the session stops by itself once the live estimate meets them.
TEST_F(LcmTest, StopsWhenTheSigmaTargetsAreMet) {
  const fs::path sim = Simulated(30, /*images=*/false);
  Profile profile = IngestProfile(sim);
  profile.ingest.estimate_every_s = 0.5;
  profile.ingest.min_data_s = 5;
  profile.ingest.duration_s = 120;  // a bound for the test; the targets stop it long before
  profile.ingest.target_sigma_translation_mm = 1.0;
  profile.ingest.target_sigma_rotation_deg = 0.05;
  profile.ingest.target_sigma_timeshift_ms = 0.5;
  lcm::LCM lcm("memq://");
  IngestSession session(profile, registry_, (dir_.path() / "ingest-targets").string());
  std::thread publisher([&] {
    PublishOptions o;
    o.speed = 0;
    PublishAslFolder(sim.string(), registry_, o, [&](const std::string& ch, int64_t, const void* data, int size) {
      lcm.publish(ch, data, static_cast<unsigned>(size));
    });
  });
  const IngestResult r = session.Run(&lcm, nullptr, {});
  publisher.join();
  EXPECT_EQ(r.stop_reason, "sigma targets met");
  ASSERT_FALSE(r.estimates.empty());
  const LiveEstimate& e = r.estimates.back();
  EXPECT_TRUE(e.targets_met);
  EXPECT_LE(e.sigma_translation_m.maxCoeff(), 1e-3);
  EXPECT_LE(e.sigma_rotation_rad.maxCoeff() * 180 / M_PI, 0.05);
  EXPECT_LE(e.sigma_timeshift_s, 0.5e-3);
}

}  // namespace
}  // namespace vical

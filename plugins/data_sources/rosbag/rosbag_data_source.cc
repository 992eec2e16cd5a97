#include "plugins/data_sources/rosbag/rosbag_data_source.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/data/clock_runs.h"
#include "core/io/image_codec.h"
#include "core/util/error.h"
#include "core/util/time.h"
#include "plugins/data_sources/asl/asl_data_source.h"
#include "plugins/data_sources/detection_cache.h"
#include "plugins/data_sources/image_stream.h"
#include "plugins/data_sources/rosbag/bag_structure.h"
#include "plugins/data_sources/kalibr_rig.h"
#include "plugins/data_sources/sensor_streams.h"

namespace vical {
namespace fs = std::filesystem;
namespace {

constexpr const char* kImuType = "sensor_msgs/Imu";
constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kCompressedType = "sensor_msgs/CompressedImage";

int64_t StampNs(const ros::Time& t) { return static_cast<int64_t>(t.toNSec()); }

template <typename T>
std::vector<int64_t> StampsOf(const std::vector<T>& items) {
  std::vector<int64_t> t;
  t.reserve(items.size());
  for (const T& x : items) t.push_back(x.t_ns);
  return t;
}

// Orders measurements by their stamps (messages that arrived out of order) and drops repeated
// stamps; returns how many were dropped.
template <typename T>
size_t SortAndDropRepeats(std::vector<T>* items) {
  std::stable_sort(items->begin(), items->end(), [](const T& a, const T& b) { return a.t_ns < b.t_ns; });
  const size_t before = items->size();
  items->erase(std::unique(items->begin(), items->end(), [](const T& a, const T& b) { return a.t_ns == b.t_ns; }),
               items->end());
  return before - items->size();
}

// The sensor_msgs/Imu messages of `topic` between `from` and `to`, in bag order.
std::vector<ImuSample> ReadImuTopic(rosbag::Bag& bag, const std::string& topic, const ros::Time& from, const ros::Time& to) {
  std::vector<ImuSample> out;
  rosbag::View view(bag, rosbag::TopicQuery(topic), from, to);
  for (const rosbag::MessageInstance& m : view) {
    const auto msg = m.instantiate<sensor_msgs::Imu>();
    if (!msg) continue;
    ImuSample s;
    s.t_ns = StampNs(msg->header.stamp);
    s.gyro = {msg->angular_velocity.x, msg->angular_velocity.y, msg->angular_velocity.z};
    s.accel = {msg->linear_acceleration.x, msg->linear_acceleration.y, msg->linear_acceleration.z};
    out.push_back(s);
  }
  return out;
}

// The messages of a sensor plugin's `topic` between `from` and `to`: each one's serialised bytes
// after its std_msgs/Header decoded by the plugin, the header's stamp its time.
std::vector<SensorSample> ReadSensorTopic(rosbag::Bag& bag, const std::string& topic, const ros::Time& from,
                                          const ros::Time& to, const SensorModel& model, size_t fields,
                                          const std::string& bag_path) {
  std::vector<SensorSample> out;
  rosbag::View view(bag, rosbag::TopicQuery(topic), from, to);
  std::vector<uint8_t> bytes;
  size_t count = 0;
  for (const rosbag::MessageInstance& m : view) {
    ++count;
    bytes.resize(m.size());
    ros::serialization::OStream os(bytes.data(), static_cast<uint32_t>(bytes.size()));
    m.write(os);
    RosMessageReader reader(bytes.data(), bytes.size(),
                            bag_path + ": topic " + topic + ", message " + std::to_string(count) + " (" + m.getDataType() + ")");
    SensorSample s;
    s.t_ns = reader.HeaderStampNs();
    s.values = model.DecodeRosMessage(m.getDataType(), &reader);
    if (s.values.size() != fields)
      VICAL_THROW(reader.what() << ": sensor '" << model.name() << "' decoded " << s.values.size() << " values, its fields are "
                                << fields);
    for (double v : s.values)
      if (!std::isfinite(v)) VICAL_THROW(reader.what() << ": a value is not finite");
    out.push_back(std::move(s));
  }
  return out;
}

// The topic of `sensor`: the profile's data.topics, else the YAML file's rostopic key, else the name
// kalibr_bagcreater (and `vical convert`) gives it (/imu0, /cam0/image_raw[/compressed]; a sensor
// plugin's stream /mag0) if the bag has it.
std::string TopicOf(const DataSourceRequest& request, const std::string& sensor, const std::string& yaml_topic,
                    const std::string& yaml_path, const std::map<std::string, std::string>& types, bool camera = false) {
  const auto it = request.topics.find(sensor);
  if (it != request.topics.end()) return it->second;
  if (!yaml_topic.empty()) return yaml_topic;
  for (const std::string& t : camera ? std::vector<std::string>{"/" + sensor + "/image_raw", "/" + sensor + "/image_raw/compressed"}
                                     : std::vector<std::string>{"/" + sensor})
    if (types.count(t)) return t;
  VICAL_THROW("no topic for '" << sensor << "': set data.topics." << sensor << " in the profile or rostopic in "
                               << yaml_path);
}

// Topic -> message type, from the bag's connections.
std::map<std::string, std::string> TopicTypes(const rosbag::Bag& bag) {
  rosbag::View all(bag);
  std::map<std::string, std::string> types;
  for (const rosbag::ConnectionInfo* c : all.getConnections()) types[c->topic] = c->datatype;
  return types;
}

void RequireTopic(const std::map<std::string, std::string>& types, const std::string& bag_path,
                  const std::string& topic, const std::vector<std::string>& allowed) {
  const auto it = types.find(topic);
  if (it == types.end()) {
    std::ostringstream os;
    for (const auto& [t, type] : types) os << (os.tellp() > 0 ? ", " : "") << t << " (" << type << ")";
    VICAL_THROW(bag_path << ": no topic '" << topic << "'; the bag has " << (types.empty() ? "no topics" : os.str()));
  }
  if (std::find(allowed.begin(), allowed.end(), it->second) == allowed.end()) {
    std::ostringstream os;
    for (const auto& a : allowed) os << (os.tellp() > 0 ? " or " : "") << a;
    VICAL_THROW(bag_path << ": topic '" << topic << "' holds " << it->second << ", expected " << os.str());
  }
}

// The next image message of `view` as an EncodedImage; false at the end.
bool NextImage(rosbag::View* view, rosbag::View::iterator* it, size_t* count, const std::string& topic, EncodedImage* out) {
  if (*it == view->end()) return false;
  const rosbag::MessageInstance& m = **it;
  out->label = topic + ", message " + std::to_string(++*count);
  if (const auto raw = m.instantiate<sensor_msgs::Image>()) {
    out->t_ns = StampNs(raw->header.stamp);
    out->raw_encoding = raw->encoding;
    out->width = static_cast<int>(raw->width);
    out->height = static_cast<int>(raw->height);
    out->step = raw->step;
    out->big_endian = raw->is_bigendian != 0;
    out->bytes = std::move(raw->data);
  } else if (const auto compressed = m.instantiate<sensor_msgs::CompressedImage>()) {
    out->t_ns = StampNs(compressed->header.stamp);
    out->bytes = std::move(compressed->data);
  } else {
    out->t_ns = StampNs(m.getTime());
    out->problem = "message of type " + m.getDataType() + " is not an image";
  }
  ++*it;
  return true;
}

}  // namespace

namespace {

Dataset LoadBag(const DataSourceRequest& request, const PluginRegistry* registry_) {
  if (!fs::is_regular_file(request.path)) VICAL_THROW(request.path << ": not a bag file");
  request.window.Check();
  const fs::path dir = fs::path(request.path).parent_path();
  const KalibrRig rig = ReadKalibrRig(request, dir.empty() ? fs::path(".") : dir, *registry_);
  CheckBagStructure(request.path);
  rosbag::Bag bag;
  bag.open(request.path, rosbag::bagmode::Read);  // its exceptions are named in Load
  const auto types = TopicTypes(bag);
  ros::Time from = ros::TIME_MIN, to = ros::TIME_MAX;
  if (!request.window.all()) {
    rosbag::View all(bag);
    const ros::Time begin = all.getBeginTime();
    from = begin + ros::Duration(request.window.from_s);
    if (request.window.to_s >= 0) to = begin + ros::Duration(request.window.to_s);
  }

  Dataset d;
  d.source = request.path;
  d.imu.noise = rig.imu.noise;
  d.target = rig.target;
  // A camera calibration's bag (request.cameras_only) needs no IMU topic.
  const std::string imu_topic =
      request.cameras_only ? std::string() : TopicOf(request, d.imu.name, rig.imu.rostopic, rig.imu_path, types);
  if (!request.cameras_only) {
    RequireTopic(types, request.path, imu_topic, {kImuType});
    d.imu.samples = ReadImuTopic(bag, imu_topic, from, to);
  }
  // A rig's further IMUs: each one's topic from data.topics, its <name>.yaml's rostopic or /<name>,
  // its noise from that YAML; ordered by stamp (no clock-run choice: their stamps must not jump back).
  for (const std::string& name : request.more_imus) {
    const std::string yaml = (fs::path(rig.imu_path).parent_path() / (name + ".yaml")).string();
    if (!fs::exists(yaml)) VICAL_THROW(request.path << ": IMU '" << name << "' has no " << yaml << " (its noise, Kalibr's imu.yaml keys)");
    const KalibrImu config = ReadKalibrImu(yaml);
    ImuStream more;
    more.name = name;
    more.noise = config.noise;
    const std::string topic = TopicOf(request, name, config.rostopic, yaml, types);
    RequireTopic(types, request.path, topic, {kImuType});
    more.samples = ReadImuTopic(bag, topic, from, to);
    if (more.samples.empty())
      VICAL_THROW(request.path << ": topic '" << topic << "' of IMU '" << name << "' has no IMU messages"
                               << (request.window.all() ? "" : " in the time window"));
    if (SplitMessageStream(StampsOf(more.samples), request.path + ": topic '" + topic + "'").size() > 1)
      VICAL_THROW(request.path << ": topic '" << topic << "': the stamps of IMU '" << name
                               << "' jump back; a further IMU's clock must not jump");
    if (const size_t dropped = SortAndDropRepeats(&more.samples); dropped > 0 && request.warn)
      request.warn(request.path + ": " + std::to_string(dropped) + " messages on '" + topic +
                   "' repeat an earlier stamp and were dropped");
    d.more_imus.push_back(std::move(more));
  }
  // Streams of sensor plugins: <prefix><n>.yaml beside imu.yaml, each on the topic of data.topics,
  // the YAML's rostopic or /<name>, in a message type its plugin decodes.
  if (!request.cameras_only) {
    const std::string yaml_dir = fs::path(rig.imu_path).parent_path().string();
    for (SensorStream& s : SensorStreamsBeside(yaml_dir, *registry_, request.warn)) {
      const std::string yaml = (fs::path(yaml_dir.empty() ? "." : yaml_dir) / (s.name + ".yaml")).string();
      const auto model = registry_->CreateSensor(s.type);
      const std::vector<std::string> ros_types = model->RosMessageTypes();
      if (ros_types.empty())
        VICAL_THROW(yaml << ": sensor '" << s.type << "' reads no bag topics (its plugin decodes no ROS message type); "
                         << "record " << s.name << " in an ASL folder (mav0/" << s.name << "/data.csv) or an LCM log");
      const std::string topic = TopicOf(request, s.name, s.config.Has("rostopic") ? s.config.Text("rostopic") : "", yaml, types);
      RequireTopic(types, request.path, topic, ros_types);
      model->Configure(s.config);
      s.samples = ReadSensorTopic(bag, topic, from, to, *model, s.fields.size(), request.path);
      if (s.samples.empty())
        VICAL_THROW(request.path << ": topic '" << topic << "' of sensor stream '" << s.name << "' has no messages"
                                 << (request.window.all() ? "" : " in the time window"));
      if (const size_t dropped = SortSensorSamples(&s.samples); dropped > 0 && request.warn)
        request.warn(request.path + ": " + std::to_string(dropped) + " messages on '" + topic +
                     "' repeat an earlier stamp and were dropped");
      d.sensors.push_back(std::move(s));
    }
  }
  // Bag order is arrival order. Stamps that jump back (SplitMessageStream) are a clock that jumped
  // (ChooseClockRuns, once the cameras are read); other steps back are messages that arrived out of
  // order: within the part kept, measurements are ordered by their stamps, duplicates dropped.
  const std::vector<ClockRun> imu_runs =
      request.cameras_only ? std::vector<ClockRun>()
                           : SplitMessageStream(StampsOf(d.imu.samples), request.path + ": topic '" + imu_topic + "'");
  if (!request.cameras_only && d.imu.samples.empty()) VICAL_THROW(request.path << ": topic '" << imu_topic << "' has no IMU messages"
                                                      << (request.window.all() ? "" : " in the time window"));
  std::vector<std::vector<ClockRun>> camera_runs;
  std::vector<std::string> camera_topics;
  std::vector<int64_t> camera_shift_ns;

  for (const KalibrCamera& kc : rig.cameras) {
    CameraStream cam = MakeCameraStream(rig, kc, *registry_);
    const std::string topic = TopicOf(request, kc.name, kc.rostopic, rig.camchain_path, types, /*camera=*/true);
    RequireTopic(types, request.path, topic, {kImageType, kCompressedType});
    const auto detector = registry_->CreateTargetDetector(d.target);
    const DetectionKey key{FileSignature(request.path) + " " + topic, d.target->Describe(), detector->Describe(),
                           WindowText(request.window)};
    auto view = std::make_shared<rosbag::View>(bag, rosbag::TopicQuery(topic), from, to);
    const size_t expected = view->size();
    auto it = std::make_shared<rosbag::View::iterator>(view->begin());
    auto count = std::make_shared<size_t>(0);
    // Runs under the detection pass's source lock: one message at a time is deserialised here; its
    // pixels move into the EncodedImage and are decoded by a worker.
    const std::string bag_path = request.path;
    const ImageProducer next = [view, it, count, topic, bag_path](EncodedImage* out) {
      try {
        return NextImage(view.get(), it.get(), count.get(), topic, out);
      } catch (const rosbag::BagException& e) {
        VICAL_THROW(bag_path << ": topic " << topic << ", message " << *count << ": the bag cannot be read on (" << e.what()
                             << "); truncated?");
      }
    };
    DetectionStats stats;
    cam.frames = DetectCameraImages(request, kc.name, key, next, expected, *detector, *d.target, kc.width, kc.height,
                                    request.path + " topic " + topic, &stats);
    cam.detection = stats;
    camera_runs.push_back(SplitMessageStream(StampsOf(cam.frames), request.path + ": topic '" + topic + "'"));
    camera_topics.push_back(request.path + " topic " + topic);
    camera_shift_ns.push_back(SecondsToNs(kc.timeshift_cam_imu.value_or(0.0)));
    d.cameras.push_back(std::move(cam));
  }

  // A clock that jumped: one part of every stream, the same stretch of time (the detections of the
  // images left out were made, and are cached, with the rest).
  bool stepped = imu_runs.size() > 1;
  for (const auto& runs : camera_runs) stepped = stepped || runs.size() > 1;
  if (stepped && request.cameras_only)
    VICAL_THROW(request.path << ": the image stamps step back; a camera calibration needs them in time order");
  if (stepped) {
    const ClockRunChoice c =
        ChooseClockRuns(imu_runs, request.path + " topic " + imu_topic, camera_runs, camera_topics, camera_shift_ns);
    const ClockRun& ir = imu_runs[c.imu];
    d.imu.samples = std::vector<ImuSample>(d.imu.samples.begin() + ir.begin, d.imu.samples.begin() + ir.end);
    for (size_t k = 0; k < d.cameras.size(); ++k) {
      if (camera_runs[k].empty()) continue;
      const ClockRun& r = camera_runs[k][c.cameras[k]];
      auto& frames = d.cameras[k].frames;
      frames = std::vector<CameraFrame>(frames.begin() + r.begin, frames.begin() + r.end);
    }
    for (const auto& n : c.notes) {
      d.notes.push_back(n);
      if (request.warn) request.warn(n);
    }
  }

  if (const size_t dropped = SortAndDropRepeats(&d.imu.samples); dropped > 0 && request.warn)
    request.warn(request.path + ": " + std::to_string(dropped) + " messages on '" + imu_topic +
                 "' repeat an earlier stamp and were dropped");
  for (size_t k = 0; k < d.cameras.size(); ++k)
    if (const size_t dropped = SortAndDropRepeats(&d.cameras[k].frames); dropped > 0 && request.warn)
      request.warn(camera_topics[k] + ": " + std::to_string(dropped) + " images repeat an earlier stamp and were dropped");
  return d;
}

}  // namespace

Dataset RosbagDataSource::Load(const DataSourceRequest& request) const {
  // librosbag-storage reports damage it meets (past the checks of CheckBagStructure) with its own
  // exceptions, when opening and while reading (rosbag::BagFormatException, found by
  // fuzz/harnesses/rosbag_harness.cc): named here with the file.
  try {
    return LoadBag(request, registry_);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    VICAL_THROW(request.path << ": cannot be read as a ROS1 bag (" << e.what()
                             << "); a recording cut short can often be repaired with `rosbag reindex`");
  }
}

void RosbagWriteOptions::Check() const {
  static const char* known[] = {"mono8", "mono16", "rgb8", "bgr8", "png", "jpeg"};
  if (std::find(std::begin(known), std::end(known), encoding) == std::end(known))
    VICAL_THROW("bag image encoding '" << encoding << "' is not known (known: mono8, mono16, rgb8, bgr8, png, jpeg)");
}

void WriteAslAsRosbag(const std::string& asl_folder, const std::string& bag_path, const RosbagWriteOptions& options,
                      const ProgressCallback& progress) {
  options.Check();
  const fs::path root(asl_folder);
  // Every IMU of mav0 (imu0, and a rig's further imu1, imu2, ...), each on /<name>.
  std::vector<std::string> imu_names = {"imu0"};
  for (int n = 1; fs::exists(root / "mav0" / ("imu" + std::to_string(n)) / "data.csv"); ++n)
    imu_names.push_back("imu" + std::to_string(n));
  std::vector<std::vector<ImuSample>> imus;
  for (const std::string& name : imu_names) imus.push_back(ReadAslImuCsv((root / "mav0" / name / "data.csv").string()));
  const auto cameras = ReadKalibrCamchain((root / "camchain.yaml").string());
  struct Item {
    int64_t t_ns;
    int camera;  // -1 - j: a sample of IMU j
    size_t index;
  };
  std::vector<Item> items;
  for (size_t j = 0; j < imus.size(); ++j)
    for (size_t i = 0; i < imus[j].size(); ++i) items.push_back({imus[j][i].t_ns, -1 - static_cast<int>(j), i});
  std::vector<std::vector<AslImage>> lists;
  for (size_t c = 0; c < cameras.size(); ++c) {
    lists.push_back(ReadAslImageList((root / "mav0" / cameras[c].name / "data.csv").string()));
    for (size_t i = 0; i < lists.back().size(); ++i) items.push_back({lists.back()[i].t_ns, static_cast<int>(c), i});
  }
  std::stable_sort(items.begin(), items.end(), [](const Item& a, const Item& b) { return a.t_ns < b.t_ns; });
  rosbag::Bag bag;
  try {
    bag.open(bag_path, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    VICAL_THROW(bag_path << ": cannot write a bag (" << e.what() << ")");
  }
  const bool compressed = options.encoding == "png" || options.encoding == "jpeg";
  for (size_t k = 0; k < items.size(); ++k) {
    const Item& item = items[k];
    ros::Time stamp;
    stamp.fromNSec(static_cast<uint64_t>(item.t_ns));
    if (item.camera < 0) {
      const size_t j = static_cast<size_t>(-1 - item.camera);
      const ImuSample& s = imus[j][item.index];
      sensor_msgs::Imu m;
      m.header.stamp = stamp;
      m.header.frame_id = imu_names[j];
      m.angular_velocity.x = s.gyro.x(), m.angular_velocity.y = s.gyro.y(), m.angular_velocity.z = s.gyro.z();
      m.linear_acceleration.x = s.accel.x(), m.linear_acceleration.y = s.accel.y(), m.linear_acceleration.z = s.accel.z();
      bag.write("/" + imu_names[j], stamp, m);
      continue;
    }
    const std::string& name = cameras[item.camera].name;
    const std::string file = (root / "mav0" / name / "data" / lists[item.camera][item.index].file).string();
    const cv::Mat grey = ReadImageFileOrThrow(file);
    if (compressed) {
      sensor_msgs::CompressedImage m;
      m.header.stamp = stamp;
      m.header.frame_id = name;
      m.format = options.encoding;
      cv::Mat eight_bits = grey;  // JPEG holds 8 bits
      if (options.encoding != "png" && grey.depth() == CV_16U) grey.convertTo(eight_bits, CV_8U, 1.0 / 257.0);
      m.data = options.encoding == "png" ? EncodePng(grey) : EncodeJpeg(eight_bits);
      bag.write("/" + name + "/image_raw/compressed", stamp, m);
      continue;
    }
    cv::Mat pixels = grey;
    if (grey.channels() != 1 && options.encoding.rfind("mono", 0) == 0) cv::cvtColor(grey, pixels, cv::COLOR_BGR2GRAY);
    if (options.encoding == "mono16" && pixels.depth() == CV_8U) pixels.convertTo(pixels, CV_16U, 257.0);
    if (options.encoding == "mono8" && pixels.depth() == CV_16U) pixels.convertTo(pixels, CV_8U, 1.0 / 257.0);
    if (options.encoding == "rgb8" || options.encoding == "bgr8") {
      if (pixels.channels() == 1) cv::cvtColor(pixels, pixels, cv::COLOR_GRAY2BGR);
      if (options.encoding == "rgb8") cv::cvtColor(pixels, pixels, cv::COLOR_BGR2RGB);
    }
    sensor_msgs::Image m;
    m.header.stamp = stamp;
    m.header.frame_id = name;
    m.width = static_cast<uint32_t>(pixels.cols);
    m.height = static_cast<uint32_t>(pixels.rows);
    m.encoding = options.encoding;
    m.is_bigendian = 0;
    m.step = static_cast<uint32_t>(pixels.cols * pixels.elemSize());
    m.data.resize(static_cast<size_t>(m.step) * m.height);
    for (int r = 0; r < pixels.rows; ++r) std::memcpy(&m.data[r * m.step], pixels.ptr(r), m.step);
    bag.write("/" + name + "/image_raw", stamp, m);
    if (progress && k % 200 == 0) progress({"write bag", double(k) / items.size(), bag_path});
  }
  bag.close();
  if (progress) progress({"write bag", 1.0, bag_path});
}

void AppendRawImages(const std::string& bag_path, const std::string& topic, const std::vector<RawImageMessage>& images) {
  rosbag::Bag bag;
  try {
    bag.open(bag_path, fs::exists(bag_path) ? rosbag::bagmode::Append : rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    VICAL_THROW(bag_path << ": cannot write a bag (" << e.what() << ")");
  }
  for (const RawImageMessage& im : images) {
    sensor_msgs::Image m;
    m.header.stamp.fromNSec(static_cast<uint64_t>(im.t_ns));
    m.encoding = im.encoding;
    m.width = static_cast<uint32_t>(im.width);
    m.height = static_cast<uint32_t>(im.height);
    m.step = static_cast<uint32_t>(im.step);
    m.data = im.data;
    bag.write(topic, m.header.stamp, m);
  }
  bag.close();
}

}  // namespace vical

#include "plugins/data_sources/rosbag/convert_command.h"

#include <cstdio>

#include "core/cli/command_line.h"
#include "core/util/error.h"
#include "plugins/data_sources/rosbag/rosbag_data_source.h"

namespace vical {
namespace {

int ConvertCommand(const std::vector<std::string>& argv, PluginRegistry&) {
  const Args a = ParseArgs(argv, {"--data", "--to-bag", "--encoding"}, {"--quiet"}, "convert");
  if (!a.Has("--data") || !a.Has("--to-bag")) VICAL_THROW("convert needs --data ASL_FOLDER --to-bag FILE.bag");
  RosbagWriteOptions options;
  options.encoding = a.Get("--encoding", options.encoding);
  ProgressPrinter printer(a.Has("--quiet"));
  WriteAslAsRosbag(a.Get("--data"), a.Get("--to-bag"), options, [&](const ProgressEvent& e) { printer(e); });
  std::printf("bag written to %s (/imu0, /camN/image_raw%s)\n", a.Get("--to-bag").c_str(),
              options.encoding == "png" || options.encoding == "jpeg" ? "/compressed" : "");
  return 0;
}

}  // namespace

void RegisterConvertCommand(PluginRegistry* r) {
  r->AddCommand({"convert", "--data ASL_DIR --to-bag FILE.bag [--encoding mono8|mono16|rgb8|bgr8|png|jpeg]",
                 "an ASL folder with images as a ROS1 bag (/imu0, /camN/image_raw or .../compressed)", ConvertCommand});
}

}  // namespace vical

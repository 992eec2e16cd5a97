#include "plugins/data_sources/rosbag/convert_command.h"

#include <cstdio>

#include "core/cli/command_line.h"
#include "core/util/error.h"
#include "plugins/data_sources/rosbag/rosbag_data_source.h"

namespace vical {
namespace {

int ConvertCommand(const Args& a, PluginRegistry&) {
  RosbagWriteOptions options;
  options.encoding = a.Get("--encoding", options.encoding);
  ProgressPrinter printer(a.Has("--quiet"));
  WriteAslAsRosbag(a.Get("--data"), a.Get("--to-bag"), options, [&](const ProgressEvent& e) { printer(e); });
  std::printf("bag written to %s (/imuN, /camN/image_raw%s)\n", a.Get("--to-bag").c_str(),
              options.encoding == "png" || options.encoding == "jpeg" ? "/compressed" : "");
  return 0;
}

}  // namespace

void RegisterConvertCommand(PluginRegistry* r) {
  r->AddCommand({"convert",
                 "an ASL folder with images as a ROS1 bag (/imuN, /camN/image_raw or .../compressed)",
                 {{"--data", "ASL_DIR", "the ASL folder (mav0/imuN/data.csv, mav0/camN/data.csv and data/)", true},
                  {"--to-bag", "FILE.bag", "the bag to write", true},
                  {"--encoding", "mono8|mono16|rgb8|bgr8|png|jpeg", "image encoding in the bag (png, jpeg: CompressedImage)"},
                  {"--quiet", "", "no progress bar"}},
                 "vical convert --data ../shared/data/euroc-imu-april --to-bag out/euroc.bag --encoding png",
                 false,
                 ConvertCommand});
}

}  // namespace vical

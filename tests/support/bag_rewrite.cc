#include "tests/support/bag_rewrite.h"

#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <stdexcept>

namespace vical::testing {

void RewriteBagStamps(const std::string& in, const std::string& out, const std::function<int64_t(int64_t)>& stamp_ns) {
  rosbag::Bag src, dst;
  src.open(in, rosbag::bagmode::Read);
  dst.open(out, rosbag::bagmode::Write);
  auto mapped = [&](const ros::Time& t) {
    ros::Time m;
    m.fromNSec(static_cast<uint64_t>(stamp_ns(static_cast<int64_t>(t.toNSec()))));
    return m;
  };
  rosbag::View view(src);
  for (const rosbag::MessageInstance& m : view) {
    if (auto imu = m.instantiate<sensor_msgs::Imu>()) {
      imu->header.stamp = mapped(imu->header.stamp);
      dst.write(m.getTopic(), m.getTime(), *imu);
    } else if (auto image = m.instantiate<sensor_msgs::Image>()) {
      image->header.stamp = mapped(image->header.stamp);
      dst.write(m.getTopic(), m.getTime(), *image);
    } else if (auto compressed = m.instantiate<sensor_msgs::CompressedImage>()) {
      compressed->header.stamp = mapped(compressed->header.stamp);
      dst.write(m.getTopic(), m.getTime(), *compressed);
    } else {
      throw std::runtime_error(in + ": message of type " + m.getDataType() + " on " + m.getTopic() + " not rewritten");
    }
  }
  dst.close();
  src.close();
}

}  // namespace vical::testing

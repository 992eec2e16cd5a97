// Harness for ROS1 bags through the rosbag data source (Debian's librosbag-storage reads the
// container; vical's code reads the messages).
#include "fuzz/harness.h"
#include "fuzz/harnesses/dataset_checks.h"

namespace vical::fuzz {

void RosBag(const uint8_t* data, size_t size) { LoadThroughSource("rosbag", "recording.bag", data, size); }

}  // namespace vical::fuzz

#pragma once
// A check of a ROS1 bag's record structure before librosbag-storage opens it. That library trusts
// the lengths in the file: a header or data length larger than the file (a cut or damaged
// recording) makes it allocate that much — gigabytes from a file of a few kilobytes (found by
// fuzz/harnesses/rosbag_harness.cc). Walks every top-level record (and the records inside
// uncompressed chunks) and checks each length against the bytes that are there; a compressed
// chunk may claim at most 1 GiB uncompressed. Throws vical::Error naming the file and the byte
// offset of the first record that does not fit. Format: the ROS bag 2.0 specification
// (wiki.ros.org/Bags/Format/2.0).
#include <string>

namespace vical {

void CheckBagStructure(const std::string& path);

}  // namespace vical

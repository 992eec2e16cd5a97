#pragma once
// Test support: a copy of a ROS1 bag with every message's header stamp mapped by `stamp_ns`
// (arrival order and record times unchanged), as a recorder whose clock jumped writes it.
#include <cstdint>
#include <functional>
#include <string>

namespace vical::testing {

void RewriteBagStamps(const std::string& in, const std::string& out, const std::function<int64_t(int64_t)>& stamp_ns);

}  // namespace vical::testing

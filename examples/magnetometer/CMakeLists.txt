# The magnetometer sensor plugin, a project of its own: it builds against an installed vical
#   cmake -S examples/magnetometer -B build-mag -DCMAKE_PREFIX_PATH=<vical's install prefix>
# and gives build-mag/plugins/libvical_magnetometer.so for `vical --plugin-path build-mag/plugins`.
cmake_minimum_required(VERSION 3.22)
project(vical_magnetometer CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(vical REQUIRED)

# The plugin: a module vical loads with dlopen. It compiles against vical's headers
# (vical::plugin_sdk); vical's own symbols resolve from the executable that loads it.
add_library(vical_magnetometer MODULE magnetometer.cc)
target_link_libraries(vical_magnetometer PRIVATE vical::plugin_sdk)
set_target_properties(vical_magnetometer PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins)

# Its tests: the functor's Jacobians against numeric differentiation, the simulator's prediction
# against the factor's, the configuration's checks. They link vical's libraries (an executable).
find_package(GTest)
if(GTest_FOUND)
  add_executable(magnetometer_test magnetometer_test.cc magnetometer.cc)
  target_link_libraries(magnetometer_test PRIVATE vical::pipeline GTest::gtest GTest::gtest_main)
endif()

# A sensor plugin to start from (docs/sensor-plugins.md): copy this folder, rename the sensor, and
# build it against an installed vical:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<vical's install prefix> && cmake --build build
#   vical plugins --plugin-path build/plugins
cmake_minimum_required(VERSION 3.22)
project(vical_altimeter CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(vical REQUIRED)
add_library(vical_altimeter MODULE altimeter.cc)
target_link_libraries(vical_altimeter PRIVATE vical::plugin_sdk)
set_target_properties(vical_altimeter PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins)

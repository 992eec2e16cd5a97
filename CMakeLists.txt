cmake_minimum_required(VERSION 3.22)
project(vical VERSION 0.1.0 LANGUAGES CXX)

# Build options. None of them changes numerical results: those belong in the profile.
option(VICAL_GUI "Build the Qt desktop application (needs Qt 5 and VTK 9)" OFF)
# LCM: AUTO builds the lcm-log source, `vical ingest` and `vical publish` when liblcm-dev is installed.
set(VICAL_LCM AUTO CACHE STRING "Build the LCM data source and live ingest (ON, OFF, AUTO)")
option(VICAL_BENCHMARKS "Build the Google Benchmark programs" ON)
# ROS1 bags: AUTO builds the rosbag data source when Debian's librosbag-storage-dev is installed.
set(VICAL_ROSBAG AUTO CACHE STRING "Build the rosbag data source (ON, OFF, AUTO)")
# libFuzzer executables of the fuzz harnesses (needs clang; the "fuzz" preset, scripts/fuzz.sh).
option(VICAL_FUZZ "Build the libFuzzer executables (clang)" OFF)
include(CTest)  # provides BUILD_TESTING (ON by default)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(yaml-cpp REQUIRED)
# imgcodecs, videoio and ccalib for the tests and benchmarks only (an independent decoder, AVI
# reader and omnidirectional camera model): vical itself reads and writes images with
# core/io/image_codec.h.
find_package(OpenCV REQUIRED COMPONENTS core imgproc calib3d imgcodecs videoio ccalib)
find_package(apriltag REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
endif()

set(VICAL_HAVE_LCM OFF)
if(NOT VICAL_LCM STREQUAL "OFF")
  find_package(PkgConfig)
  find_program(LCM_GEN lcm-gen)
  if(PkgConfig_FOUND)
    pkg_check_modules(LCM IMPORTED_TARGET lcm)
  endif()
  if(LCM_FOUND AND LCM_GEN)
    set(VICAL_HAVE_LCM ON)
  elseif(VICAL_LCM STREQUAL "ON")
    message(FATAL_ERROR "VICAL_LCM=ON but LCM (liblcm-dev, lcm-gen from liblcm-bin, libglib2.0-dev) was not found")
  else()
    message(STATUS "LCM ingest not built: liblcm-dev / lcm-gen not found (scripts/install-deps.sh lcm)")
  endif()
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(VicalHelpers)
set(VICAL_HAVE_ROSBAG OFF)
if(NOT VICAL_ROSBAG STREQUAL "OFF")
  if(VICAL_ROSBAG STREQUAL "ON")
    find_package(RosbagStorage REQUIRED)
  else()
    find_package(RosbagStorage QUIET)
  endif()
  if(RosbagStorage_FOUND)
    set(VICAL_HAVE_ROSBAG ON)
  else()
    message(STATUS "rosbag data source not built: librosbag-storage-dev / libsensor-msgs-dev not found")
  endif()
endif()

add_subdirectory(core)
add_subdirectory(plugins)
if(VICAL_HAVE_LCM)
  add_subdirectory(plugins/lcm)
endif()
add_subdirectory(app)
add_subdirectory(ui)
add_subdirectory(fuzz)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(VICAL_BENCHMARKS)
  add_subdirectory(bench)
endif()

# The plugin SDK (docs/sensor-plugins.md): what an out-of-tree plugin compiles against, vical's
# headers and those of the libraries its API shows (Eigen, Ceres, yaml-cpp). A plugin links none of
# vical's libraries: their symbols resolve from the executable that loads it (ENABLE_EXPORTS).
add_library(vical_plugin_sdk INTERFACE)
target_include_directories(vical_plugin_sdk INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include>)
target_link_libraries(vical_plugin_sdk INTERFACE Eigen3::Eigen Ceres::ceres yaml-cpp)
set_target_properties(vical_plugin_sdk PROPERTIES EXPORT_NAME plugin_sdk)
install(TARGETS vical_plugin_sdk EXPORT vicalTargets)

# Installation: libraries, headers and a CMake package (find_package(vical), targets vical::*).
include(CMakePackageConfigHelpers)
install(DIRECTORY core plugins DESTINATION include FILES_MATCHING PATTERN "*.h"
        PATTERN "*_test*" EXCLUDE)
install(EXPORT vicalTargets NAMESPACE vical:: DESTINATION lib/cmake/vical)
configure_package_config_file(cmake/vicalConfig.cmake.in ${CMAKE_BINARY_DIR}/vicalConfig.cmake
                              INSTALL_DESTINATION lib/cmake/vical)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/vicalConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/vicalConfig.cmake ${CMAKE_BINARY_DIR}/vicalConfigVersion.cmake
        DESTINATION lib/cmake/vical)

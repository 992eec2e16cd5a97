cmake_minimum_required(VERSION 3.22)
project(vical VERSION 0.1.0 LANGUAGES CXX)

# Build options. None of them changes numerical results: those belong in the profile.
option(VICAL_GUI "Build the Qt desktop application (needs Qt 5 and VTK 9)" OFF)
option(VICAL_LCM "Build the LCM data source and live ingest (needs LCM)" OFF)
option(VICAL_BENCHMARKS "Build the Google Benchmark programs" ON)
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
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
find_package(apriltag REQUIRED)
find_package(Threads REQUIRED)
if(BUILD_TESTING)
  find_package(GTest REQUIRED)
endif()

if(VICAL_LCM)
  message(FATAL_ERROR "VICAL_LCM=ON: the LCM data source and live ingest are not part of this version yet")
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(VicalHelpers)

add_subdirectory(core)
add_subdirectory(plugins)
add_subdirectory(app)
add_subdirectory(ui)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(VICAL_BENCHMARKS)
  add_subdirectory(bench)
endif()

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

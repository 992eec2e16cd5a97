# LCM at the edge: the message types (lcm-gen at build time), the lcm-log data source, live ingest
# the publisher and their commands. Nothing else links LCM.
set(VICAL_LCM_TYPES imu_t image_t corners_t sensor_t)
set(VICAL_LCM_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(_headers "")
set(_sources "")
foreach(t ${VICAL_LCM_TYPES})
  list(APPEND _headers ${VICAL_LCM_GEN_DIR}/vical_lcm/${t}.hpp)
  list(APPEND _sources ${CMAKE_CURRENT_SOURCE_DIR}/messages/${t}.lcm)
endforeach()
add_custom_command(
  OUTPUT ${_headers}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${VICAL_LCM_GEN_DIR}
  COMMAND ${LCM_GEN} --cpp --cpp-std c++11 --cpp-hpath ${VICAL_LCM_GEN_DIR} ${_sources}
  DEPENDS ${_sources}
  COMMENT "lcm-gen: vical_lcm message types")
add_custom_target(vical_lcm_messages DEPENDS ${_headers})

vical_add_library(lcm
  SOURCES channel_monitor.cc log_reader.cc lcm_log_source.cc publish.cc ingest.cc lcm_commands.cc register_lcm.cc
  PUBLIC_LINK vical_plugins PkgConfig::LCM
  PRIVATE_LINK opencv_core)
add_dependencies(vical_lcm vical_lcm_messages)
target_include_directories(vical_lcm PUBLIC $<BUILD_INTERFACE:${VICAL_LCM_GEN_DIR}>)
target_include_directories(vical_lcm SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(vical_lcm PUBLIC VICAL_HAVE_LCM=1)
# LCM's coretypes decode doubles by writing through int64_t pointers: under strict aliasing GCC
# (-O2 and up) may keep a value-initialised message's zeros (measured: every decoded angular rate
# read back as 0). Everything that includes the generated headers gets -fno-strict-aliasing.
target_compile_options(vical_lcm PUBLIC -fno-strict-aliasing)

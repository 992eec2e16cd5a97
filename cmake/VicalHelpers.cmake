# Helper functions shared by every layer.
#
# vical_add_library(NAME SOURCES ... [PUBLIC_LINK ...] [PRIVATE_LINK ...])
#   One library target per layer, named vical_<NAME>, include root at the repository top so that
#   headers are included as "core/<layer>/<file>.h".
function(vical_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LINK;PRIVATE_LINK" ${ARGN})
  add_library(vical_${name} ${ARG_SOURCES})
  target_include_directories(vical_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:include>)
  target_link_libraries(vical_${name} PUBLIC ${ARG_PUBLIC_LINK} PRIVATE ${ARG_PRIVATE_LINK})
  target_compile_options(vical_${name} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  set_target_properties(vical_${name} PROPERTIES EXPORT_NAME ${name})  # vical::<layer> when installed
  install(TARGETS vical_${name} EXPORT vicalTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
endfunction()

# vical_add_test(NAME SOURCES ... LINK ...)
#   A GoogleTest executable registered with CTest. Tests run from the build directory;
#   VICAL_SHARED_DATA points at ../shared/data next to the source tree (may be absent).
function(vical_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINK;LABELS;PROPERTIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LINK} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    VICAL_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}" ${ARG_PROPERTIES})
endfunction()

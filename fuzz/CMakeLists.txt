# Fuzz harnesses (fuzz/harness.h). Every build compiles them into vical_fuzz_replay, which CTest
# runs over the committed seeds and the inputs of defects found (fuzz/seeds/<harness>/,
# fuzz/regressions/<harness>/). With VICAL_FUZZ=ON (clang; the "fuzz" preset) each harness also
# becomes a libFuzzer executable fuzz_<harness> (scripts/fuzz.sh runs them).
set(_harness_sources
  harness.cc
  harnesses/registry.cc
  harnesses/text_readers.cc
  harnesses/results_json.cc
  harnesses/run_files.cc
  harnesses/image_detect.cc
  harnesses/image_decode.cc)
set(_harnesses asl_imu_csv asl_image_list_csv asl_corners_csv kalibr_camchain kalibr_imu kalibr_target profile
               batch_manifest results_json plots_json comparison_json discovery_json coverage_json frame_ledger imu_residuals
               image_detect image_decode)
if(VICAL_HAVE_LCM)
  list(APPEND _harness_sources harnesses/lcm_harnesses.cc)
  list(APPEND _harnesses lcm_log lcm_message)
endif()
if(VICAL_HAVE_ROSBAG)
  list(APPEND _harness_sources harnesses/rosbag_harness.cc)
  list(APPEND _harnesses rosbag)
endif()

add_library(vical_fuzz_harnesses STATIC ${_harness_sources})
target_include_directories(vical_fuzz_harnesses PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(vical_fuzz_harnesses SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vical_fuzz_harnesses PUBLIC vical_all_plugins opencv_core)
target_compile_definitions(vical_fuzz_harnesses PRIVATE
  VICAL_FUZZ_LCM=$<BOOL:${VICAL_HAVE_LCM}> VICAL_FUZZ_ROSBAG=$<BOOL:${VICAL_HAVE_ROSBAG}>)

add_executable(vical_fuzz_replay replay_main.cc)
target_link_libraries(vical_fuzz_replay PRIVATE vical_fuzz_harnesses)
if(BUILD_TESTING)
  foreach(h IN LISTS _harnesses)
    set(_extra)
    if(h STREQUAL "profile")
      set(_extra ${PROJECT_SOURCE_DIR}/profiles)  # the repository's profiles are the profile seeds
    endif()
    add_test(NAME fuzz_replay.${h}
             COMMAND vical_fuzz_replay ${h} ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${h}
                     ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${h} ${_extra})
    set_tests_properties(fuzz_replay.${h} PROPERTIES LABELS fuzz)
  endforeach()
endif()

if(VICAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "VICAL_FUZZ=ON needs clang (libFuzzer): configure with the 'fuzz' preset")
  endif()
  add_custom_target(fuzzers)
  foreach(h IN LISTS _harnesses)
    add_executable(fuzz_${h} entry.cc)
    target_compile_definitions(fuzz_${h} PRIVATE VICAL_FUZZ_HARNESS="${h}")
    target_link_libraries(fuzz_${h} PRIVATE vical_fuzz_harnesses)
    target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzzers fuzz_${h})
  endforeach()
  file(WRITE ${CMAKE_BINARY_DIR}/fuzz_harnesses.txt "${_harnesses}")
endif()

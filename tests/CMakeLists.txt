# Test executables. Heavy autodiff instantiations (the functor tests) are in their own executable
# so that the others compile quickly.
include(GoogleTest)

set(VICAL_TEST_LINK vical_plugins vical_simulation GTest::gmock)

vical_add_test(vical_unit_tests
  SOURCES ${PROJECT_SOURCE_DIR}/core/spline/uniform_bspline_test.cc
          ${PROJECT_SOURCE_DIR}/core/geometry/so3_test.cc
          ${PROJECT_SOURCE_DIR}/core/geometry/manifolds_test.cc
          ${PROJECT_SOURCE_DIR}/core/pipeline/profile_test.cc
          ${PROJECT_SOURCE_DIR}/core/pipeline/results_reader_test.cc
          ${PROJECT_SOURCE_DIR}/core/pipeline/run_files_test.cc
          ${PROJECT_SOURCE_DIR}/core/pipeline/fleet_test.cc
          ${PROJECT_SOURCE_DIR}/core/pipeline/report_html_test.cc
          ${PROJECT_SOURCE_DIR}/core/diagnostics/statistics_test.cc
          ${PROJECT_SOURCE_DIR}/core/solver/block_cholesky_test.cc
          ${PROJECT_SOURCE_DIR}/core/solver/solver_test.cc
          ${PROJECT_SOURCE_DIR}/core/solver/fixed_information_test.cc
          ${PROJECT_SOURCE_DIR}/core/diagnostics/residual_report_test.cc
          ${PROJECT_SOURCE_DIR}/core/util/atomic_file_test.cc
          ${PROJECT_SOURCE_DIR}/core/io/image_codec_test.cc
          ${PROJECT_SOURCE_DIR}/plugins/plugins_test.cc
          ${PROJECT_SOURCE_DIR}/plugins/detectors/detectors_test.cc
  LINK ${VICAL_TEST_LINK} opencv_imgcodecs opencv_imgproc opencv_videoio opencv_ccalib LABELS unit)
target_include_directories(vical_unit_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

vical_add_test(vical_functor_tests
  SOURCES ${PROJECT_SOURCE_DIR}/core/estimator/functors/functors_test.cc
          ${PROJECT_SOURCE_DIR}/plugins/camera_errors/direct/direct_test.cc
  LINK ${VICAL_TEST_LINK} opencv_imgproc LABELS unit)

add_subdirectory(${PROJECT_SOURCE_DIR}/examples/plugin ${CMAKE_BINARY_DIR}/examples/plugin)
vical_add_test(vical_integration_tests
  SOURCES integration/simulation_test.cc integration/discovery_test.cc integration/euroc_test.cc
          integration/image_sources_test.cc integration/checkerboard_test.cc
          integration/plugin_abi_test.cc integration/kill_test.cc integration/degenerate_data_test.cc
          integration/camera_calibration_test.cc integration/rig_test.cc integration/direct_calibration_test.cc
          integration/direct_real_images_test.cc
  LINK ${VICAL_TEST_LINK} LABELS integration)
add_dependencies(vical_integration_tests example_plugin wrong_version_plugin not_a_plugin vical
                 bad_sensor_plugin_1 bad_sensor_plugin_2 bad_sensor_plugin_3)
target_link_libraries(vical_integration_tests PRIVATE opencv_core opencv_imgcodecs opencv_calib3d)
target_include_directories(vical_integration_tests SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(vical_integration_tests PRIVATE
  VICAL_EXAMPLE_PLUGIN_DIR="${CMAKE_BINARY_DIR}/examples/plugin/example_plugin_dir"
  VICAL_WRONG_VERSION_PLUGIN="$<TARGET_FILE:wrong_version_plugin>"
  VICAL_NOT_A_PLUGIN="$<TARGET_FILE:not_a_plugin>"
  VICAL_BAD_SENSOR_PLUGIN_1="$<TARGET_FILE:bad_sensor_plugin_1>"
  VICAL_BAD_SENSOR_PLUGIN_2="$<TARGET_FILE:bad_sensor_plugin_2>"
  VICAL_BAD_SENSOR_PLUGIN_3="$<TARGET_FILE:bad_sensor_plugin_3>"
  VICAL_BINARY="$<TARGET_FILE:vical>")
# Plugins resolve vical's symbols from the executable that loads them.
set_target_properties(vical_integration_tests PROPERTIES ENABLE_EXPORTS ON)
if(VICAL_HAVE_ROSBAG)
  # Bags whose clock jumped, written with librosbag-storage (its ROS includes and C++17 for this file
  # only, as in plugins/).
  target_sources(vical_integration_tests PRIVATE support/bag_rewrite.cc)
  get_target_property(_rosbag_includes RosbagStorage::RosbagStorage INTERFACE_INCLUDE_DIRECTORIES)
  set_source_files_properties(support/bag_rewrite.cc PROPERTIES INCLUDE_DIRECTORIES "${_rosbag_includes}"
                                                               COMPILE_OPTIONS "-std=c++17")
  target_link_libraries(vical_integration_tests PRIVATE ${RosbagStorage_LIBRARIES})
endif()

# The command line (app/): its parsing and its command table.
vical_add_test(vical_app_tests SOURCES ${PROJECT_SOURCE_DIR}/app/commands_test.cc LINK vical_app_commands GTest::gmock
  LABELS unit)
add_dependencies(vical_app_tests vical example_plugin)
target_compile_definitions(vical_app_tests PRIVATE
  VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  VICAL_BINARY="$<TARGET_FILE:vical>"
  VICAL_EXAMPLE_PLUGIN_DIR="${CMAKE_BINARY_DIR}/examples/plugin/example_plugin_dir")

# Alone: their pass criterion is wall-clock (a stop honoured within 1 s), which the suite's own
# parallel load would measure instead.
vical_add_test(vical_stop_tests SOURCES integration/stop_test.cc LINK ${VICAL_TEST_LINK} vical_app_commands
  LABELS integration PROPERTIES RUN_SERIAL TRUE)

if(VICAL_HAVE_LCM)
  vical_add_test(vical_lcm_tests SOURCES integration/lcm_test.cc LINK vical_lcm ${VICAL_TEST_LINK} LABELS integration)
endif()
if(VICAL_HAVE_LCM)
  # Separate processes: a killed ingest, and real UDP multicast in a private network namespace.
  foreach(t kill_test udpm_netns_test)
    add_test(NAME lcm.${t} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lcm/${t}.sh $<TARGET_FILE:vical> ${PROJECT_SOURCE_DIR}
                                   ${CMAKE_BINARY_DIR}/lcm_${t})
    # Alone: their pass criteria are wall-clock (a kill after 10 s, real-time multicast).
    set_tests_properties(lcm.${t} PROPERTIES LABELS integration SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
  endforeach()
endif()

# The report in headless Chromium (tests/browser/run.sh; skipped without chromium and the driver:
# scripts/install-deps.sh report). Its calibrate, compare and discover runs take about 2 minutes.
add_test(NAME browser.report COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/browser/run.sh $<TARGET_FILE:vical> ${PROJECT_SOURCE_DIR}
                                     ${CMAKE_BINARY_DIR}/browser_report)
set_tests_properties(browser.report PROPERTIES LABELS integration SKIP_RETURN_CODE 77 TIMEOUT 900)

# A real single-node Slurm cluster (scripts/install-deps.sh cluster): vical batch as a job array
# and the merge (tests/cluster/slurm_test.sh; skipped where the daemons cannot start).
add_test(NAME cluster.slurm
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cluster/slurm_test.sh $<TARGET_FILE:vical> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/slurm_test)
set_tests_properties(cluster.slurm PROPERTIES SKIP_RETURN_CODE 77 LABELS integration RUN_SERIAL TRUE TIMEOUT 1200)

# The sensor-plugin SDK: vical installed into a prefix, the magnetometer plugin (examples/magnetometer)
# built out of tree against it and run by the installed vical (tests/sdk/magnetometer_plugin.sh).
# It installs the whole build, so it runs once everything is built.
add_test(NAME sdk.magnetometer
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sdk/magnetometer_plugin.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/sdk_magnetometer)
set_tests_properties(sdk.magnetometer PROPERTIES LABELS integration TIMEOUT 900)

find_package(benchmark REQUIRED)
add_executable(vical_bench_euroc euroc_bench.cc)
target_link_libraries(vical_bench_euroc PRIVATE vical_plugins benchmark::benchmark)
target_compile_definitions(vical_bench_euroc PRIVATE VICAL_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")

add_executable(vical_bench_detection detection_bench.cc)
target_link_libraries(vical_bench_detection PRIVATE vical_plugins vical_simulation benchmark::benchmark opencv_imgcodecs)
target_include_directories(vical_bench_detection SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(vical_bench_detection PRIVATE VICAL_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")

add_executable(vical_bench_streaming streaming_bench.cc)
target_link_libraries(vical_bench_streaming PRIVATE vical_plugins vical_simulation benchmark::benchmark opencv_imgcodecs)
target_include_directories(vical_bench_streaming SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

if(VICAL_HAVE_LCM)
  add_executable(vical_bench_ingest ingest_bench.cc)
  target_link_libraries(vical_bench_ingest PRIVATE vical_lcm vical_simulation benchmark::benchmark opencv_imgcodecs)
  target_include_directories(vical_bench_ingest SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()

add_executable(vical_bench_checkerboard checkerboard_bench.cc)
target_link_libraries(vical_bench_checkerboard PRIVATE vical_plugins vical_simulation benchmark::benchmark opencv_imgcodecs)
target_include_directories(vical_bench_checkerboard SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(vical_bench_checkerboard PRIVATE VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(vical_bench_report report_bench.cc)
target_link_libraries(vical_bench_report PRIVATE vical_plugins benchmark::benchmark nlohmann_json::nlohmann_json)
target_compile_definitions(vical_bench_report PRIVATE VICAL_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")

add_executable(vical_bench_camera_calibration camera_calibration_bench.cc)
target_link_libraries(vical_bench_camera_calibration PRIVATE vical_plugins benchmark::benchmark)
target_compile_definitions(vical_bench_camera_calibration PRIVATE VICAL_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")

add_executable(vical_bench_batch batch_bench.cc)
target_link_libraries(vical_bench_batch PRIVATE benchmark::benchmark)
add_dependencies(vical_bench_batch vical)
target_compile_definitions(vical_bench_batch PRIVATE VICAL_BINARY="$<TARGET_FILE:vical>" VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(vical_bench_rig rig_bench.cc)
target_link_libraries(vical_bench_rig PRIVATE vical_plugins vical_simulation benchmark::benchmark)
target_compile_definitions(vical_bench_rig PRIVATE VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(vical_bench_direct direct_bench.cc)
target_link_libraries(vical_bench_direct PRIVATE vical_plugins vical_simulation benchmark::benchmark)

add_executable(vical_bench_direct_calibration direct_calibration_bench.cc)
target_link_libraries(vical_bench_direct_calibration PRIVATE vical_plugins vical_simulation)
target_compile_definitions(vical_bench_direct_calibration PRIVATE VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(vical_bench_direct_exposure direct_exposure_study.cc)
target_link_libraries(vical_bench_direct_exposure PRIVATE vical_plugins vical_simulation)
target_compile_definitions(vical_bench_direct_exposure PRIVATE VICAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

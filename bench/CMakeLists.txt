find_package(benchmark REQUIRED)
add_executable(vical_bench_euroc euroc_bench.cc)
target_link_libraries(vical_bench_euroc PRIVATE vical_plugins benchmark::benchmark)
target_compile_definitions(vical_bench_euroc PRIVATE VICAL_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")

# Google Benchmark programs, one per component.
add_executable(camera_bench camera_bench.cc)
target_link_libraries(camera_bench PRIVATE legtrack::core benchmark::benchmark)

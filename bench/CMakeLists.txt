# Google Benchmark programs; the README's speed figures come from here.
add_executable(capture_bench capture_bench.cc)
target_link_libraries(capture_bench PRIVATE legtrack::capture benchmark::benchmark)

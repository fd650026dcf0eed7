# Google Benchmark programs (figures quoted in the README).
add_executable(model_bench model_bench.cc)
target_link_libraries(model_bench PRIVATE legtrack::model benchmark::benchmark)

# Google Benchmark programs (build/bin) and the peer comparisons that read their exports.
add_executable(prior_bench prior_bench.cc)
target_link_libraries(prior_bench PRIVATE legtrack::prior benchmark::benchmark)

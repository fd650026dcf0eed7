# bench: filled in by its component
add_executable(calib_bench calib_bench.cc)
target_link_libraries(calib_bench PRIVATE legtrack::calib benchmark::benchmark)
target_link_options(calib_bench PRIVATE "LINKER:--as-needed")

# Google Benchmark programs (build/bin/).

# render_bench: rasteriser throughput, silhouettes + ids and all buffers at 640x480 and 1280x1024.
legtrack_add_executable(render_bench SOURCES render_bench.cc DEPS legtrack::render benchmark::benchmark)

# Google Benchmark programs, one per component; scripts/bench.sh runs them all.
legtrack_add_executable(camera_bench SOURCES camera_bench.cc DEPS legtrack::core benchmark::benchmark)
legtrack_add_executable(render_bench SOURCES render_bench.cc DEPS legtrack::render benchmark::benchmark)
legtrack_add_executable(textured_scene_bench SOURCES textured_scene_bench.cc DEPS legtrack::render benchmark::benchmark)

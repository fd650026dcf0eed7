# Google Benchmark programs (build/bin), one per component; scripts/bench.sh runs them all, and the
# peer comparison scripts here read their exports.
legtrack_add_executable(camera_bench SOURCES camera_bench.cc DEPS legtrack::core benchmark::benchmark)
legtrack_add_executable(render_bench SOURCES render_bench.cc DEPS legtrack::render benchmark::benchmark)
legtrack_add_executable(calib_bench SOURCES calib_bench.cc DEPS legtrack::calib benchmark::benchmark)
legtrack_add_executable(prior_bench SOURCES prior_bench.cc DEPS legtrack::prior benchmark::benchmark)
legtrack_add_executable(model_bench SOURCES model_bench.cc DEPS legtrack::model benchmark::benchmark)
legtrack_add_executable(capture_bench SOURCES capture_bench.cc DEPS legtrack::markers benchmark::benchmark)
legtrack_add_executable(simulate_bench SOURCES simulate_bench.cc DEPS legtrack::sim benchmark::benchmark)
legtrack_add_executable(textured_scene_bench SOURCES textured_scene_bench.cc DEPS legtrack::render benchmark::benchmark)
legtrack_add_executable(convert_bench SOURCES convert_bench.cc DEPS legtrack::ik benchmark::benchmark)
legtrack_add_executable(calibration_bench SOURCES calibration_bench.cc DEPS legtrack::calib legtrack::sim benchmark::benchmark)
legtrack_add_executable(track_bench SOURCES track_bench.cc DEPS legtrack::track legtrack::sim benchmark::benchmark)
# Not a benchmark: the keypoint helper of bench/track_pose2sim.sh (the real-footage run of docs/VALIDATION.md).
legtrack_add_executable(pose2sim_keypoints SOURCES pose2sim_keypoints.cc DEPS legtrack::model legtrack::markers legtrack::calib CLI11::CLI11)
legtrack_add_executable(scan_fit_bench SOURCES scan_fit_bench.cc DEPS legtrack::scan_fit legtrack::sim benchmark::benchmark)
# Not a benchmark: Pose2Sim's reference pose against the tracked one, scored in the images (the
# decisive check of docs/VALIDATION.md "Tracking real footage").
legtrack_add_executable(pose2sim_reference_support SOURCES pose2sim_reference_support.cc
  DEPS legtrack::track_tool legtrack::evaluate legtrack::capture_io legtrack::markers CLI11::CLI11)

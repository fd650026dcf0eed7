# The bad-input suite (issue 16): the tools run on bad input, full and read-only disks, and
# killed midway. Links only legtrack::core (no OpenCV: ctest starts one process per case). Every case
# runs a tool (e2e); those on modified copies of the shared data are real_data.
legtrack_add_test(bad_input_test
  SOURCES
    bad_input_test.cc
    cases_calibrate.cc
    cases_convert.cc
    cases_model_prior.cc
    cases_simulate.cc
    commands.cc
    harness.cc
    known_failures.cc
  DEPS legtrack::core
  LABEL e2e
  REAL_DATA "Calibrate/BadInput.FailsCleanly/jpg_truncated:Convert/BadInput.FailsCleanly/c3d_truncated:Convert/BadInput.FailsCleanly/c3d_zero_frames"
)
add_dependencies(bad_input_test legtrack-calibrate legtrack-convert legtrack-evaluate legtrack-model legtrack-prior legtrack-track
  legtrack-simulate)

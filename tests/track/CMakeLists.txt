legtrack_add_test(track_test
  SOURCES
    pose_solver_test.cc
    segmentation_test.cc
  # sim: the generated ring rig the solver tests' cameras come from, and the frame the segmentation's
  # real-image case draws in-process (no files, no tool).
  DEPS legtrack::track legtrack::sim
)

# The track stage on a small session the test simulates itself (library calls, no tool run).
legtrack_add_test(track_stage_test
  SOURCES
    track_stage_test.cc
  DEPS legtrack::track_tool legtrack::sim legtrack::core_io
)

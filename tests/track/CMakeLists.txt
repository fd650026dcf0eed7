legtrack_add_test(track_test
  SOURCES
    pose_solver_test.cc
  # sim: the generated ring rig the tests' cameras come from.
  DEPS legtrack::track legtrack::sim
)

legtrack_add_test(motion_test
  SOURCES
    motion_test.cc
  DEPS legtrack::motion
)

legtrack_add_test(core_test
  SOURCES
    io_test.cc
    opensim_storage_test.cc
    rigid_test.cc
  DEPS legtrack::core
)

legtrack_add_test(model_test
  SOURCES
    kinematics_test.cc
    model_files_test.cc
    motion_test.cc
  DEPS legtrack::model
)

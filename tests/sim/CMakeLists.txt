legtrack_add_test(sim_test
  SOURCES
    disturbances_test.cc
    random_test.cc
    rig_generator_test.cc
  DEPS legtrack::sim
)

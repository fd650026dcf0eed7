legtrack_add_test(sim_test
  SOURCES
    disturbances_test.cc
    random_test.cc
    rig_generator_test.cc
  DEPS legtrack::sim
)

# Whole sessions (links imgcodecs: PNG files are what it checks).
legtrack_add_test(simulate_test
  SOURCES simulate_test.cc
  DEPS legtrack::sim legtrack::core_io legtrack::model legtrack::calib yaml-cpp
  E2E "Simulate.*"
)
# The command-line tests run the executable.
add_dependencies(simulate_test legtrack-simulate)

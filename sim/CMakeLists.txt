# Synthetic lab sessions: ring rigs, disturbances, scenarios, the drawn subject, the lab, markers,
# scans and whole sessions (legtrack-simulate).
legtrack_add_library(sim
  SOURCES
    body.cc
    disturbances.cc
    lab_scene.cc
    markers.cc
    random.cc
    rig_generator.cc
    scan.cc
    scenario.cc
    session_simulator.cc
  PUBLIC_DEPS legtrack::core legtrack::render legtrack::model legtrack::capture
  PRIVATE_DEPS opencv_core opencv_imgproc legtrack::core_io legtrack::model_tool
               legtrack::calib
)

legtrack_add_executable(legtrack-simulate
  SOURCES legtrack_simulate_main.cc
  DEPS legtrack::sim CLI11::CLI11
)

legtrack_add_library(sim
  SOURCES
    disturbances.cc
    random.cc
    rig_generator.cc
  PUBLIC_DEPS legtrack::core
  PRIVATE_DEPS opencv_core opencv_imgproc
)

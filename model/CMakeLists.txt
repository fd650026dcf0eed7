# The leg model: kinematic chain, surface mesh, markers, shape parameters, model files, and the
# procedural motion (walking from normative curves, jumping jack) with angles CSV / .mot output.
# PCL is used by mesh_ply.cc only (PRIVATE: no PCL types in the headers).
legtrack_add_library(model
  SOURCES
    anthropometry.cc
    kinematics.cc
    leg_model.cc
    mesh.cc
    mesh_ply.cc
    model_generator.cc
    model_io.cc
    motion.cc
    motion_io.cc
  PUBLIC_DEPS legtrack::core
  PRIVATE_DEPS legtrack_pcl
)

# The library side of legtrack-model: posed meshes and pictures (core_io brings OpenCV's
# imgcodecs, render_io the legend's text through imgproc, so they stay out of legtrack::model and its
# unit tests).
legtrack_add_library(model_tool
  SOURCES model_tool.cc
  PUBLIC_DEPS legtrack::model
  PRIVATE_DEPS legtrack::render legtrack::render_io legtrack::core_io
)

legtrack_add_executable(legtrack-model
  SOURCES legtrack_model_main.cc
  DEPS legtrack::model_tool CLI11::CLI11
)

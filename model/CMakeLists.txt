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
    shaped_model.cc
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

# The subject fit from a surface scan (legtrack-fit --scan): the scan read, the articulated ICP,
# its outputs and picture. PCL and Ceres PRIVATE: no PCL or Ceres type in its headers.
legtrack_add_library(scan_fit
  SOURCES
    scan_cloud.cc
    scan_fit.cc
    scan_fit_match.cc
    scan_fit_outputs.cc
    scan_fit_picture.cc
    scan_fit_prepare.cc
    scan_fit_solve.cc
  PUBLIC_DEPS legtrack::model
  PRIVATE_DEPS legtrack::render legtrack::render_io legtrack::core_io legtrack_pcl_scan Ceres::ceres
)

legtrack_add_executable(legtrack-model
  SOURCES legtrack_model_main.cc
  DEPS legtrack::model_tool CLI11::CLI11
)

# The tracker (sections 2 and 3 of the paper): docs/ARCHITECTURE.md, track/tracker.h.
legtrack_add_library(track
  SOURCES
    model_view.cc
    pose_solver.cc
  PUBLIC_DEPS legtrack::core legtrack::model legtrack::prior Eigen3::Eigen
  PRIVATE_DEPS legtrack::render
)
